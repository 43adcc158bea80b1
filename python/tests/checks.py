"""Checks of an atlas from its arrays alone, independent of unfold's own evaluation: applied
alike to xatlas's and unfold's results."""

from __future__ import annotations

import numpy as np


def check_parametrize(result, positions, indices):
    """What xatlas-python's ``parametrize`` promises: shapes, dtypes, ranges, and every input
    face once, in order, on the same corners."""
    vmapping, out, uvs = result
    n, f = len(positions), len(indices)
    assert vmapping.dtype == np.uint32 and vmapping.ndim == 1
    assert out.dtype == np.uint32 and out.shape == (f, 3)
    assert uvs.dtype == np.float32 and uvs.shape == (len(vmapping), 2)
    assert np.isfinite(uvs).all()
    assert uvs.min() >= 0.0 and uvs.max() <= 1.0
    assert vmapping.max() < n
    assert out.max() < len(vmapping)
    # Output face i is input face i: the same three input vertices in the same order.
    np.testing.assert_array_equal(vmapping[out], indices)
    # Every output vertex is used by a face.
    assert len(np.unique(out)) == len(vmapping)


def signed_areas(uv, faces):
    t = np.asarray(uv, dtype=np.float64)[faces]
    return 0.5 * (
        (t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1])
        - (t[:, 2, 0] - t[:, 0, 0]) * (t[:, 1, 1] - t[:, 0, 1])
    )


def charts(faces, n_vertices):
    """Chart of each face: faces sharing an output vertex are in one chart (label
    propagation to a fixed point)."""
    faces = np.asarray(faces, dtype=np.int64)
    label = np.arange(n_vertices)
    while True:
        fl = label[faces].min(axis=1)
        new = label.copy()
        for k in range(3):
            np.minimum.at(new, faces[:, k], fl)
        if np.array_equal(new, label):
            break
        label = new
    _, chart = np.unique(label[faces[:, 0]], return_inverse=True)
    return chart


def flips(uv, faces):
    """Faces whose signed UV area is not of their chart's orientation (the sign of the chart's
    summed area)."""
    a = signed_areas(uv, faces)
    c = charts(faces, len(uv))
    orient = np.sign(np.bincount(c, weights=a))
    return int(np.sum(a * orient[c] <= 0))


def overlaps(uv, faces, samples=1024):
    """Sample points of the UVs' box covered by the interiors of two triangles (a margin of a
    thousandth of a sample apart): 0 where no two triangles overlap by more than that."""
    uv = np.asarray(uv, dtype=np.float64)
    lo, hi = uv.min(0), uv.max(0)
    scale = (samples - 1) / max((hi - lo).max(), 1e-300)
    p = (uv - lo) * scale
    count = np.zeros((samples, samples), dtype=np.int32)
    for tri in p[faces]:
        x0, y0 = np.floor(tri.min(0)).astype(int)
        x1, y1 = np.ceil(tri.max(0)).astype(int)
        xs, ys = np.meshgrid(np.arange(x0, x1 + 1), np.arange(y0, y1 + 1))
        pts = np.column_stack([xs.ravel(), ys.ravel()]).astype(np.float64)
        a, b, c = tri
        area = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1])
        if area == 0:
            continue
        s = np.sign(area)
        e = 1e-3 * np.hypot(*(b - a)) + 1e-3 * np.hypot(*(c - b)) + 1e-3 * np.hypot(*(a - c))

        def edge(p0, p1):
            return s * ((p1[0] - p0[0]) * (pts[:, 1] - p0[1]) - (p1[1] - p0[1]) * (pts[:, 0] - p0[0]))

        inside = (edge(a, b) > e) & (edge(b, c) > e) & (edge(c, a) > e)
        q = pts[inside].astype(int)
        np.add.at(count, (q[:, 1].clip(0, samples - 1), q[:, 0].clip(0, samples - 1)), 1)
    return int((count > 1).sum())


def efficiency(uv, faces):
    """Summed UV area over the area of the UVs' bounding box."""
    ext = np.asarray(uv, dtype=np.float64).max(0) - np.asarray(uv, dtype=np.float64).min(0)
    return float(np.abs(signed_areas(uv, faces)).sum() / (ext[0] * ext[1]))
