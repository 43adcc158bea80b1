#!/usr/bin/env python3
"""ARAP energy at the best uniform scale, symmetric Dirichlet energy and flips of a UV map.

Usage: python3 benches/bijective_ref.py MESH.obj MAP.obj   (MAP's vt per corner or per vertex)
Prints JSON. Computed here with numpy, independently of unfold: per triangle the signed
singular values s1 ≥ |s2| of the Jacobian from an isometric frame (s2 < 0 where flipped);
ARAP = Σ A ((k s1 − 1)² + (k s2 − 1)²) / Σ A at the scale k = Σ A (s1 + s2) / Σ A (s1² + s2²)
that minimises it; symmetric Dirichlet as benches/slim_ref.py (UVs scaled to the 3D area).
"""
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from slim_ref import energy, read_obj  # noqa: E402


def arap_best_scale(V, F, UV, FT):
    x0, x1, x2 = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    a, b = x1 - x0, x2 - x0
    la = np.linalg.norm(a, axis=1)
    cr = np.linalg.norm(np.cross(a, b), axis=1)
    area = 0.5 * cr
    q2x, q2y = np.einsum("ij,ij->i", a, b) / la, cr / la
    u0, u1, u2 = UV[FT[:, 0]], UV[FT[:, 1]], UV[FT[:, 2]]
    D = np.stack([u1 - u0, u2 - u0], 2)
    inv = np.stack([np.stack([q2y, -q2x], 1), np.stack([np.zeros_like(la), la], 1)], 1) / (la * q2y)[:, None, None]
    J = np.einsum("tij,tjk->tik", D, inv)
    s = np.linalg.svd(J, compute_uv=False)
    det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
    s1, s2 = s[:, 0], np.where(det < 0, -s[:, 1], s[:, 1])
    k = np.sum(area * (s1 + s2)) / np.sum(area * (s1 * s1 + s2 * s2))
    return float(np.sum(area * ((k * s1 - 1) ** 2 + (k * s2 - 1) ** 2)) / area.sum())


def main():
    V, F, _, _ = read_obj(sys.argv[1])
    _, F2, UV, FT = read_obj(sys.argv[2])
    if UV is None:
        raise SystemExit("no UVs in " + sys.argv[2])
    if FT is None:
        FT = F2
    sd, flipped = energy(V, F, UV, FT)
    print(json.dumps({"faces": int(len(F)), "arap": arap_best_scale(V, F, UV, FT),
                      "symmetric_dirichlet": sd if np.isfinite(sd) else None, "flipped": flipped}))


if __name__ == "__main__":
    main()
