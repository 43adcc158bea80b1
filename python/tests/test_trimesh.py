"""unfold_uv.trimesh.unwrap returns what trimesh's own Trimesh.unwrap returns."""

import numpy as np
import pytest

import unfold_uv
from checks import check_parametrize

trimesh = pytest.importorskip("trimesh")
pytest.importorskip("xatlas")


def test_unwrap_like_trimesh(mesh):
    v, f = mesh("gc_fox")
    tm = trimesh.Trimesh(vertices=v, faces=f, process=False)
    ours = unfold_uv.trimesh.unwrap(tm)
    theirs = tm.unwrap()  # xatlas
    for r in (ours, theirs):
        assert isinstance(r, trimesh.Trimesh)
        assert isinstance(r.visual, trimesh.visual.TextureVisuals)
        assert r.faces.shape == f.shape
        assert r.visual.uv.shape == (len(r.vertices), 2)
        # Vertices split by the vertex mapping: every face on the same positions.
        np.testing.assert_allclose(r.vertices[r.faces], v[f])
    vm, ii, uv = unfold_uv.parametrize(v, f)
    np.testing.assert_allclose(ours.visual.uv, uv, atol=1e-6)
    np.testing.assert_array_equal(ours.faces, ii)
    check_parametrize((vm, ii.astype(np.uint32), ours.visual.uv.astype(np.float32)), v, f)
