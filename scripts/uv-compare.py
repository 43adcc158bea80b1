#!/usr/bin/env python3
"""Compares the UVs of two OBJ files of the same mesh (same faces in the same order, e.g.
unfold's output and another program's) corner by corner, after the best similarity
(scale, rotation, translation; Umeyama 1991) of the first onto the second, since a conformal
map is defined up to one. Prints the largest and the RMS corner distance relative to the
second map's UV bounding-box diagonal, and the fitted scale. Polygons are compared corner by
corner as written.

Usage: scripts/uv-compare.py A.obj B.obj   (needs numpy)
"""
import json
import sys

import numpy as np


def corners(path):
    vt, fv, ft = [], [], []
    with open(path) as f:
        for line in f:
            p = line.split()
            if not p:
                continue
            if p[0] == "vt":
                vt.append([float(p[1]), float(p[2])])
            elif p[0] == "f":
                for s in p[1:]:
                    q = s.split("/")
                    fv.append(int(q[0]))
                    ft.append(int(q[1]))
    return np.array(fv), np.array(vt)[np.array(ft) - 1]


(va, a), (vb, b) = corners(sys.argv[1]), corners(sys.argv[2])
if len(va) != len(vb) or (va != vb).any():
    sys.exit("the two files do not list the same faces in the same order")
ma, mb = a.mean(0), b.mean(0)
x, y = a - ma, b - mb
# b ≈ s R a + t: R from the SVD of the cross-covariance, without reflection.
u, sig, vh = np.linalg.svd(y.T @ x)
d = np.diag([1.0, np.sign(np.linalg.det(u @ vh))])
r = u @ d @ vh
s = (sig * np.diag(d)).sum() / (x**2).sum()
fit = s * x @ r.T + mb
diag = np.linalg.norm(b.max(0) - b.min(0))
e = np.linalg.norm(fit - b, axis=1) / diag
print(json.dumps({"max": float(e.max()), "rms": float(np.sqrt((e**2).mean())), "scale": float(s)}))
