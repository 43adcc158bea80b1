#!/usr/bin/env python3
"""libigl's SLIM (symmetric Dirichlet) from a given start, and the energy of any UV map.

Usage:
  python3 benches/slim_ref.py run MESH.obj START.obj --iterations 50 [--uv-out OUT.obj]
      libigl's slim_precompute + slim_solve from the UVs (`vt`) of START.obj; prints JSON with
      the times and the energy of the result.
  python3 benches/slim_ref.py energy MESH_WITH_UV.obj
      prints JSON with the energy of the file's UVs.

The energies are computed here, independently of unfold: the area-weighted mean of
s1² + s2² + s1⁻² + s2⁻² = ‖J‖²_F (1 + det(J)⁻²) over the triangles, after the UVs are scaled
uniformly so that their area equals the 3D area (the issue's normalisation). Also reported:
triangles with non-positive UV area ("flipped"); `energy` also prints the conformal energy
(s1 − s2)²/2 (signed s2) at the same scale, and ABF's angle energy (see abf_energy).

Written against the nanobind binding libigl 2.6.x (`import igl`):
  slim_precompute(V, F:int32, V_init, slim_energy, b:int32, bc, soft_p) -> SLIMData
  slim_solve(data, iter_num) -> V_o
"""
import argparse
import json
import os
import sys
import time

for var in ("IGL_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import numpy as np  # noqa: E402


def read_obj(path):
    """Positions, UVs (or None) and triangles (fans of polygons), vt indices per corner."""
    v, vt, f, ft = [], [], [], []
    with open(path) as fh:
        for line in fh:
            p = line.split()
            if not p:
                continue
            if p[0] == "v":
                v.append([float(x) for x in p[1:4]])
            elif p[0] == "vt":
                vt.append([float(x) for x in p[1:3]])
            elif p[0] == "f":
                idx, tix = [], []
                for c in p[1:]:
                    s = c.split("/")
                    i = int(s[0])
                    idx.append(i - 1 if i > 0 else len(v) + i)
                    if len(s) > 1 and s[1]:
                        j = int(s[1])
                        tix.append(j - 1 if j > 0 else len(vt) + j)
                for k in range(1, len(idx) - 1):
                    f.append([idx[0], idx[k], idx[k + 1]])
                    if len(tix) == len(idx):
                        ft.append([tix[0], tix[k], tix[k + 1]])
    V = np.array(v, dtype=np.float64)
    F = np.array(f, dtype=np.int64)
    UV = np.array(vt, dtype=np.float64) if vt else None
    FT = np.array(ft, dtype=np.int64) if ft else None
    return V, F, UV, FT


def energy(V, F, UV, FT, conformal=False):
    """Scaled mean symmetric Dirichlet energy and flip count (see the module doc); with
    `conformal`, also the scaled mean conformal energy (s1 − s2)²/2 = ‖J‖²/2 − det J (LSCM's,
    with signed s2; finite with flips too)."""
    x0, x1, x2 = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    a, b = x1 - x0, x2 - x0
    la = np.linalg.norm(a, axis=1)
    cr = np.linalg.norm(np.cross(a, b), axis=1)
    area = 0.5 * cr
    # Isometric frame: q1 = (|a|, 0), q2 = (a·b/|a|, |a×b|/|a|).
    q1x = la
    q2x = np.einsum("ij,ij->i", a, b) / la
    q2y = cr / la
    u0, u1, u2 = UV[FT[:, 0]], UV[FT[:, 1]], UV[FT[:, 2]]
    d1, d2 = u1 - u0, u2 - u0
    uv_area2 = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    flipped = int(np.sum(~(uv_area2 > 0)))
    # |area|: a mirrored map (negative total) is scaled too, and its flips counted above.
    s = np.sqrt(area.sum() / abs(0.5 * uv_area2.sum()))
    d1, d2 = d1 * s, d2 * s
    # J = [d1 d2] [q1 q2]^-1, [q1 q2] = [[q1x, q2x], [0, q2y]].
    det_q = q1x * q2y
    inv = np.stack([np.stack([q2y, -q2x], 1), np.stack([np.zeros_like(q1x), q1x], 1)], 1) / det_q[:, None, None]
    D = np.stack([d1, d2], 2)  # rows u, v; columns edges
    J = np.einsum("tij,tjk->tik", D, inv)
    fro = np.einsum("tij,tij->t", J, J)
    det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        sd = fro * (1.0 + 1.0 / (det * det))
    e = float(np.sum(area * sd) / area.sum()) if flipped == 0 else float("inf")
    if conformal:
        c = float(np.sum(area * (0.5 * fro - det)) / area.sum())
        return e, flipped, c
    return e, flipped


def corner_angles(P, F):
    """Unsigned corner angles (#F, 3) of the triangles F over points P (2D or 3D)."""
    if P.shape[1] == 2:
        P = np.column_stack([P, np.zeros(len(P))])
    out = np.empty((len(F), 3))
    for k in range(3):
        u = P[F[:, (k + 1) % 3]] - P[F[:, k]]
        v = P[F[:, (k + 2) % 3]] - P[F[:, k]]
        out[:, k] = np.arctan2(np.linalg.norm(np.cross(u, v), axis=1), np.einsum("ij,ij->i", u, v))
    return out


def abf_energy(V, F, UV, FT):
    """ABF's energy Σ (α − β)² / β² (Sheffer and de Sturler 2001): α the UV angles, β the 3D
    angles scaled to sum to 2π around interior vertices (vertices of no boundary edge)."""
    beta = corner_angles(V, F)
    e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    uniq, cnt = np.unique(e, axis=0, return_counts=True)
    boundary = np.zeros(len(V), bool)
    boundary[uniq[cnt == 1].ravel()] = True
    total = np.zeros(len(V))
    np.add.at(total, F.ravel(), beta.ravel())
    inner = ~boundary[F]
    beta = np.where(inner, beta * (2 * np.pi / np.where(total[F] > 0, total[F], 1)), beta)
    uv = np.zeros((len(V), 2))
    uv[F.ravel()] = UV[FT.ravel()]
    alpha = corner_angles(uv, F)
    return float(np.sum((alpha - beta) ** 2 / beta ** 2))


def main():
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("mesh")
    r.add_argument("start")
    r.add_argument("--iterations", type=int, default=50)
    r.add_argument("--uv-out", default=None)
    e = sub.add_parser("energy")
    e.add_argument("mesh")
    args = ap.parse_args()
    if args.cmd == "energy":
        V, F, UV, FT = read_obj(args.mesh)
        en, fl, c = energy(V, F, UV, FT, conformal=True)
        print(json.dumps({"mesh": args.mesh, "energy": en, "flipped": fl, "conformal": c,
                          "abf_energy": abf_energy(V, F, UV, FT)}))
        return
    import igl

    V, F, _, _ = read_obj(args.mesh)
    _, Fs, UV, FT = read_obj(args.start)
    if UV is None or FT is None or not np.array_equal(Fs, F):
        sys.exit("start file must be the mesh with one vt per vertex")
    start = np.zeros((V.shape[0], 2))
    start[F.reshape(-1)] = UV[FT.reshape(-1)]
    # The same start as unfold's SLIM: scaled uniformly so that its UV area is the 3D area.
    x0, x1, x2 = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    area3 = 0.5 * np.linalg.norm(np.cross(x1 - x0, x2 - x0), axis=1).sum()
    d1, d2 = start[F[:, 1]] - start[F[:, 0]], start[F[:, 2]] - start[F[:, 0]]
    start *= np.sqrt(area3 / (0.5 * np.sum(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])))
    e0, f0 = energy(V, F, start, F)
    F32 = np.asfortranarray(F.astype(np.int32))
    Vf = np.asfortranarray(V)
    init = np.asfortranarray(start)
    b = np.zeros(0, dtype=np.int32)
    bc = np.asfortranarray(np.zeros((0, 2)))
    t0 = time.perf_counter()
    data = igl.slim_precompute(Vf, F32, init, igl.MappingEnergyType.SYMMETRIC_DIRICHLET, b, bc, 0.0)
    t1 = time.perf_counter()
    uv = igl.slim_solve(data, args.iterations)
    t2 = time.perf_counter()
    uv = np.asarray(uv)[:, :2]
    en, fl = energy(V, F, uv, F)
    if args.uv_out:
        with open(args.uv_out, "w") as fh:
            for p in V:
                fh.write(f"v {p[0]!r} {p[1]!r} {p[2]!r}\n")
            for p in uv:
                fh.write(f"vt {p[0]!r} {p[1]!r}\n")
            for t in F:
                fh.write("f " + " ".join(f"{i + 1}/{i + 1}" for i in t) + "\n")
    print(json.dumps({
        "mesh": args.mesh, "faces": int(F.shape[0]), "iterations": args.iterations,
        "start_energy": e0, "start_flipped": f0,
        "precompute_s": t1 - t0, "solve_s": t2 - t1, "total_s": t2 - t0,
        "energy": en, "flipped": fl,
    }))


if __name__ == "__main__":
    main()
