#!/usr/bin/env python3
"""Distortion of the UV maps in OBJ files, computed here from the file alone (independent of
`unfold metrics`): area-weighted means over triangles with positive 3D area of
|ln σ1σ2 − c| at the best uniform scale c (the weighted median of ln σ1σ2) and of σ1/σ2
(∞ where a triangle flips), with σ1 ≥ σ2 the singular values of each triangle's Jacobian.
Polygons are fanned from their first corner.

Usage: scripts/uv-stats.py FILE.obj...   (prints one JSON line a file; needs numpy)
"""
import json
import sys

import numpy as np


def read(path):
    v, vt, tri = [], [], []
    with open(path) as f:
        for line in f:
            p = line.split()
            if not p:
                continue
            if p[0] == "v":
                v.append([float(x) for x in p[1:4]])
            elif p[0] == "vt":
                vt.append([float(x) for x in p[1:3]])
            elif p[0] == "f":
                c = [(int(s.split("/")[0]), int(s.split("/")[1])) for s in p[1:]]
                for k in range(1, len(c) - 1):
                    tri.append([c[0], c[k], c[k + 1]])
    t = np.array(tri) - 1
    return np.array(v)[t[:, :, 0]], np.array(vt)[t[:, :, 1]]


def stats(path):
    x, u = read(path)
    e1, e2 = x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]
    n = np.cross(e1, e2)
    a3 = 0.5 * np.linalg.norm(n, axis=1)
    keep = a3 > 1e-12 * a3.max()
    e1, e2, n, a3, u = e1[keep], e2[keep], n[keep], a3[keep], u[keep]
    # An orthonormal frame of each triangle's plane.
    b1 = e1 / np.linalg.norm(e1, axis=1)[:, None]
    b2 = np.cross(n / np.linalg.norm(n, axis=1)[:, None], b1)
    p = np.stack([np.einsum("ij,ij->i", e, b) for e in (e1, e2) for b in (b1, b2)], 1).reshape(-1, 2, 2)
    q = np.stack([u[:, 1] - u[:, 0], u[:, 2] - u[:, 0]], 1)
    # J p_k = q_k for the two edges: J = Qᵀ (Pᵀ)⁻¹.
    j = np.einsum("nki,nkj->nij", q, np.linalg.inv(p).transpose(0, 2, 1))
    s = np.linalg.svd(j, compute_uv=False)
    det = np.linalg.det(j)
    w = a3 / a3.sum()
    flipped = int((det <= 0).sum())
    la = np.log(np.abs(det) + 1e-300)
    o = np.argsort(la)
    c = la[o][np.searchsorted(np.cumsum(w[o]), 0.5)]
    ratio = np.where(det > 0, s[:, 0] / np.maximum(s[:, 1], 1e-300), np.inf)
    return {
        "file": path,
        "triangles": int(keep.sum()),
        "flipped": flipped,
        "area_distortion_best_scale": float((w * np.abs(la - c)).sum()),
        "mean_stretch_ratio": float((w * ratio).sum()),
    }


for f in sys.argv[1:]:
    print(json.dumps(stats(f)))
