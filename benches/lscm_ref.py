#!/usr/bin/env python3
"""LSCM with libigl's tutorial pins: libigl's `igl.lscm` against `unfold param --method lscm
--pins I,J`, both judged by the conformal energy computed here.

Usage: python3 benches/lscm_ref.py [--unfold target/release/unfold] MESH.obj...
Pins: the first vertex of libigl's `boundary_loop` and the one half a loop on, at (0, 0) and
(d, 0), d their 3D distance (unfold's convention; libigl gets the same positions). Energy:
E_C = Σ_t A_t ((a − d)² + (b + c)²) / 2 over the Jacobians J = [[a, b], [c, d]] from isometric
frames, in the pins' scale (no rescaling). Prints one line per mesh: both energies, the
relative difference (unfold − libigl) / libigl and both flip counts.
"""
import argparse
import os
import subprocess
import sys
import tempfile

import igl
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from slim_ref import read_obj  # noqa: E402


def conformal(V, F, UV):
    p0, p1, p2 = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    e1, e2 = p1 - p0, p2 - p0
    n = np.cross(e1, e2)
    A = 0.5 * np.linalg.norm(n, axis=1)
    x = e1 / np.linalg.norm(e1, axis=1)[:, None]
    y = np.cross(n / np.linalg.norm(n, axis=1)[:, None], x)
    X = np.stack([np.stack([(e1 * x).sum(1), (e1 * y).sum(1)], 1),
                  np.stack([(e2 * x).sum(1), (e2 * y).sum(1)], 1)], 2)
    U = np.stack([UV[F[:, 1]] - UV[F[:, 0]], UV[F[:, 2]] - UV[F[:, 0]]], 2)
    J = U @ np.linalg.inv(X)
    a, b, c, d = J[:, 0, 0], J[:, 0, 1], J[:, 1, 0], J[:, 1, 1]
    return float((A * ((a - d) ** 2 + (b + c) ** 2) / 2).sum()), int((a * d - b * c <= 0).sum())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--unfold", default="target/release/unfold")
    ap.add_argument("meshes", nargs="+")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for m in a.meshes:
            V, F, _, _ = read_obj(m)
            bnd = igl.boundary_loop(F)
            pins = np.array([bnd[0], bnd[len(bnd) // 2]], dtype=np.int64)
            d = np.linalg.norm(V[pins[0]] - V[pins[1]])
            uv_igl, _ = igl.lscm(V, F, pins, np.array([[0.0, 0.0], [d, 0.0]]))
            e_igl, f_igl = conformal(V, F, uv_igl)
            out = os.path.join(tmp, "lscm.obj")
            subprocess.run([a.unfold, "param", m, "-o", out, "--method", "lscm", "--pins",
                            f"{pins[0]},{pins[1]}", "--backend", "cpu", "-q"], check=True)
            _, _, UV, FT = read_obj(out)
            uv = np.zeros((len(V), 2))
            uv[F.ravel()] = UV[FT.ravel()]
            e_u, f_u = conformal(V, F, uv)
            rel = (e_u - e_igl) / e_igl if e_igl > 0 else float("nan")
            print(f"{os.path.basename(m)} faces {len(F)} boundary {len(bnd)} libigl {e_igl:.12e} "
                  f"unfold {e_u:.12e} rel {rel:+.3e} flips {f_igl}/{f_u}")


if __name__ == "__main__":
    main()
