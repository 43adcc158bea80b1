#!/usr/bin/env python3
"""libigl reference results (ARAP + LSCM parameterisation) for one disk mesh.

Usage: python3 benches/libigl_ref.py MESH.obj [--iterations 100] [--uv-out DIR]
                                     [--threads N] [--repeat R] [--check-iters]
Prints ONE JSON object on stdout.  Written against the nanobind binding
libigl 2.6.3 (`import igl`), whose signatures were checked by introspection:
  boundary_loop(F:int64) -> int64 loop
  map_vertices_to_circle(V, bnd:int32) -> (#bnd,2)
  harmonic(V, F, b:int64, bc, k) -> W
  ARAPData() (fields n, G, energy, with_dynamics, f_ext, h, ym, max_iter, vel;
             defaults: energy=DEFAULT, with_dynamics=False, max_iter=10 (!))
  arap_precomputation(V, F, dim, b:int32, data) -> None (fills data)
  arap_solve(bc, data, U0) -> U   (U0 is not modified; result is returned)
  lscm(V, F, b:int64, bc) -> (UV, Q)
"""
import argparse
import json
import os
import sys
import time

ap = argparse.ArgumentParser()
ap.add_argument("mesh")
ap.add_argument("--iterations", type=int, default=100)
ap.add_argument("--uv-out", default=None)
ap.add_argument("--threads", type=int, default=None)
ap.add_argument("--repeat", type=int, default=1)
ap.add_argument("--check-iters", action="store_true",
                help="also report ARAP energy for max_iter=1,10,iterations and "
                     "check that one call with max_iter=k equals k calls with max_iter=1")
args = ap.parse_args()

# Thread env vars must be set before numpy / igl are imported.  libigl itself
# (no OpenMP in this wheel) reads IGL_NUM_THREADS in igl::default_num_threads().
if args.threads is not None:
    for var in ("IGL_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                "MKL_NUM_THREADS", "EIGEN_NUM_THREADS"):
        os.environ[var] = str(args.threads)

import numpy as np  # noqa: E402
import igl  # noqa: E402


# ---------------------------------------------------------------- energies
def jacobian_svals(V, F, UV):
    """Per-triangle signed singular values (s1 >= s2, s2 < 0 iff det J < 0),
    det J and 3D areas. J maps the triangle, laid out in an isometric local 2D
    frame (positively oriented w.r.t. the face normal), onto its UV triangle."""
    p0, p1, p2 = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    e1, e2 = p1 - p0, p2 - p0
    n = np.cross(e1, e2)
    dbl_area = np.linalg.norm(n, axis=1)
    x = e1 / np.linalg.norm(e1, axis=1)[:, None]          # local frame axis 1
    y = np.cross(n / dbl_area[:, None], x)                # axis 2 (n x x)
    X = np.empty((len(F), 2, 2))                          # columns: e1, e2 in 2D
    X[:, 0, 0] = np.einsum("ij,ij->i", e1, x); X[:, 1, 0] = 0.0
    X[:, 0, 1] = np.einsum("ij,ij->i", e2, x); X[:, 1, 1] = np.einsum("ij,ij->i", e2, y)
    q0, q1, q2 = UV[F[:, 0]], UV[F[:, 1]], UV[F[:, 2]]
    U = np.stack([q1 - q0, q2 - q0], axis=2)              # columns: UV edges
    J = U @ np.linalg.inv(X)
    s = np.linalg.svd(J, compute_uv=False)                # s[:,0] >= s[:,1] >= 0
    det = np.linalg.det(J)
    s[:, 1] *= np.where(det < 0, -1.0, 1.0)
    return s[:, 0], s[:, 1], det, 0.5 * dbl_area


def arap_energy(V, F, UV):
    s1, s2, det, A = jacobian_svals(V, F, UV)
    E = np.sum(A * ((s1 - 1) ** 2 + (s2 - 1) ** 2)) / np.sum(A)
    return float(E), int(np.sum(det < 0))


def conformal_energy(V, F, UV):
    s1, s2, det, A = jacobian_svals(V, F, UV)
    return float(np.sum(A * (s1 - s2) ** 2 / 2) / np.sum(A)), int(np.sum(det < 0))


def signed_uv_area(F, UV):
    a, b, c = UV[F[:, 0]], UV[F[:, 1]], UV[F[:, 2]]
    return float(0.5 * np.sum((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1])
                              - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])))


# ---------------------------------------------------------------- libigl runs
def run_harmonic(V, F):
    bnd = igl.boundary_loop(F)                            # longest boundary loop, ordered
    bnd_uv = igl.map_vertices_to_circle(                  # unit circle, arc-length spacing
        np.asfortranarray(V), bnd.astype(np.int32))
    uv0 = igl.harmonic(V, F, bnd, bnd_uv, 1)              # k=1: cotan-Laplace harmonic map
    return bnd, uv0


def run_arap(V, F, b, bc, uv0, iters):
    data = igl.ARAPData()
    data.with_dynamics = False                            # no dynamics / inertia term
    data.energy = igl.ARAP_ENERGY_TYPE_ELEMENTS           # per-triangle rotations (2D param.)
    data.max_iter = iters                                 # binding default is 10!
    t0 = time.perf_counter()
    # dim=2 with 3D V: libigl projects each triangle isometrically to the plane,
    # builds cotan Laplacian, covariance scatter + rhs matrices, factors with b fixed.
    igl.arap_precomputation(V, F, 2, b.astype(np.int32), data)
    t1 = time.perf_counter()
    # exactly data.max_iter local(rotation fit)/global(linear solve) steps, no early stop
    uv = igl.arap_solve(bc, data, uv0)
    t2 = time.perf_counter()
    return uv, t1 - t0, t2 - t1, data


def main():
    V, F = igl.read_triangle_mesh(args.mesh)              # float64 (#V,3), int64 (#F,3)
    out = {"mesh": os.path.basename(args.mesh), "vertices": int(V.shape[0]),
           "faces": int(F.shape[0])}

    best = {}
    for _ in range(max(1, args.repeat)):
        t0 = time.perf_counter()
        bnd, uv0 = run_harmonic(V, F)
        t_h = time.perf_counter() - t0
        b = np.array([bnd[0]])                            # one pinned vertex ...
        bc = uv0[b]                                       # ... kept at its harmonic position
        uv, t_p, t_s, data = run_arap(V, F, b, bc, uv0, args.iterations)
        for k, t in (("harmonic", t_h), ("precompute", t_p), ("solve", t_s),
                     ("total", t_h + t_p + t_s)):
            best[k] = min(best.get(k, np.inf), t)

    E, flips = arap_energy(V, F, uv)
    E0, flips0 = arap_energy(V, F, uv0)
    area0 = signed_uv_area(F, uv0)
    out["arap"] = {
        "iterations": int(data.max_iter), "energy_type": str(data.energy),
        "with_dynamics": bool(data.with_dynamics),
        "fixed_vertex": int(b[0]), "first_boundary_vertex": int(bnd[0]),
        "boundary_length": int(len(bnd)),
        "start_signed_area": area0, "start_orientation_positive": area0 > 0,
        "energy": E, "flipped": flips, "start_energy": E0, "start_flipped": flips0,
        "time": best,
    }

    if args.check_iters:
        # ARAP state between calls is just U (no dynamics), so k calls with
        # max_iter=1 must reproduce one call with max_iter=k if k steps really ran.
        ks = sorted({1, 10, args.iterations})
        out["arap"]["energy_by_max_iter"] = {
            str(k): arap_energy(V, F, run_arap(V, F, b, bc, uv0, k)[0])[0] for k in ks}
        stepped = uv0
        data1 = run_arap(V, F, b, bc, uv0, 1)[3]
        for _ in range(args.iterations):
            stepped = igl.arap_solve(bc, data1, stepped)
        out["arap"]["stepped_vs_single_call_max_abs_diff"] = float(np.max(np.abs(stepped - uv)))

    # LSCM with libigl's tutorial pins: two boundary vertices half a loop apart
    bl = np.array([bnd[0], bnd[len(bnd) // 2]])
    bcl = np.array([[0.0, 0.0], [1.0, 0.0]])
    t0 = time.perf_counter()
    uvl, _Q = igl.lscm(V, F, bl, bcl)                     # returns (UV, Q energy matrix)
    t_l = time.perf_counter() - t0
    d = np.linalg.norm(V[bl[0]] - V[bl[1]])
    uvl_scaled = (uvl - uvl[bl[0]]) * (d / np.linalg.norm(uvl[bl[1]] - uvl[bl[0]]))
    Ec, flips_l = conformal_energy(V, F, uvl_scaled)
    out["lscm"] = {"pins": [int(i) for i in bl], "pin_distance_3d": float(d),
                   "time": t_l, "conformal_energy": Ec, "flipped": flips_l}

    threads = {"requested": args.threads,
               "IGL_NUM_THREADS": os.environ.get("IGL_NUM_THREADS"),
               "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS"),
               "cpu_count": os.cpu_count()}
    try:
        from threadpoolctl import threadpool_info
        threads["blas"] = [{"api": i.get("internal_api"), "threads": i.get("num_threads")}
                           for i in threadpool_info()]
    except ImportError:
        pass
    out["threads"] = threads

    if args.uv_out:
        os.makedirs(args.uv_out, exist_ok=True)
        stem = os.path.splitext(os.path.basename(args.mesh))[0]
        for name, U in (("arap", uv), ("lscm", uvl), ("harmonic", uv0)):
            np.savetxt(os.path.join(args.uv_out, f"{stem}.{name}.txt"), U, fmt="%.17g")

    json.dump(out, sys.stdout)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
