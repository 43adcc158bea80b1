"""unfold_uv.ray.run over 20 meshes, one of them corrupt, on a local Ray cluster: the corrupt
one must be reported failed and every other done.

    python bench/ray_20.py [--mode atlas|param] [--num-cpus 2] [--address ADDRESS]

Nineteen meshes of ../shared/meshes (every category: disks, closed, higher genus, polygons,
non-manifold) and one truncated OBJ; outputs and summary.csv in a temporary folder (or
--out). Exit status 0 when the corrupt file failed and the other 19 are ok.
"""

import argparse
import pathlib
import shutil
import sys
import tempfile
import time

SHARED = pathlib.Path(__file__).resolve().parents[2].parent / "shared" / "meshes"

MESHES = [
    "gc_cat_head", "c3d_suzanne", "gc_fox", "gp_slice", "igl_decimated_knight", "c3d_beetle",
    "gp_bunny_quad", "gp_bunny_tutte", "bff_hemisphere", "os_torus", "igl_truck", "igl_cow",
    "c3d_spot", "c3d_alligator", "igl_fertility", "bff_spothead", "bff_maze",
    "bff_punctured_torus", "c3d_homer",
]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--mode", default="atlas", choices=["atlas", "param"])
    ap.add_argument("--num-cpus", type=int, default=2)
    ap.add_argument("--address", default=None, help="an existing cluster (ray.init(address=...))")
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    import ray

    import unfold_uv.ray

    work = pathlib.Path(a.out or tempfile.mkdtemp(prefix="unfold-ray-"))
    src = work / "in"
    src.mkdir(parents=True, exist_ok=True)
    paths = []
    for n in MESHES:
        shutil.copy(SHARED / f"{n}.obj", src / f"{n}.obj")
        paths.append(str(src / f"{n}.obj"))
    corrupt = src / "corrupt.obj"
    corrupt.write_bytes((SHARED / "gc_fox.obj").read_bytes()[:5000] + b"\nf 1 2 999999\n")
    paths.insert(len(paths) // 2, str(corrupt))
    if a.address:
        ray.init(address=a.address)
    else:
        ray.init(num_cpus=a.num_cpus, include_dashboard=False, log_to_driver=False)
    opts = {"cut": "auto", "method": "lscm"} if a.mode == "param" else {}
    t0 = time.perf_counter()
    rows = unfold_uv.ray.run(paths, work / "out", mode=a.mode, **opts)
    wall = time.perf_counter() - t0
    for r in rows:
        print(f"{pathlib.Path(r['file']).name:26s} {r['status']:7s} {r['faces'] or '':>7} {r['seconds']:7.2f} s  {r['error'] or ''}")
    ok = [r for r in rows if r["status"] == "ok"]
    print(f"{len(rows)} files, {len(ok)} ok, {len(rows) - len(ok)} failed; {wall:.1f} s wall; summary {work / 'out' / 'summary.csv'}")
    good = all(r["status"] == ("failed" if r["file"] == str(corrupt) else "ok") for r in rows) and len(rows) == 20
    print("PASS" if good else "FAIL")
    sys.exit(0 if good else 1)


if __name__ == "__main__":
    main()
