"""`param` from Python against the CLI's own `--report` time (prepare + setup + solve) on the
same mesh and options: the binding's overhead (array checks and copies, the thread hand-off,
the result arrays; with report=True also the metrics the CLI computes after its timed
phases).

    python bench/param_vs_cli.py [MESH.obj] [--cli target/release/unfold] [--runs 3] [CLI OPTIONS...]

Default: c3d_nefertiti (99,938 faces, closed) with --cut auto --backend cpu (ARAP, 100
iterations at most). Medians of --runs runs.
"""

import argparse
import json
import pathlib
import statistics
import subprocess
import tempfile
import time

import unfold_uv

ROOT = pathlib.Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared" / "meshes"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mesh", nargs="?", default=str(SHARED / "c3d_nefertiti.obj"))
    ap.add_argument("--cli", default=str(ROOT / "target" / "release" / "unfold"))
    ap.add_argument("--runs", type=int, default=3)
    a, rest = ap.parse_known_args()
    opts = rest or ["--cut", "auto", "--backend", "cpu"]
    kw = {k.lstrip("-").replace("-", "_"): v for k, v in zip(opts[::2], opts[1::2])}
    for k in ("iterations",):
        if k in kw:
            kw[k] = int(kw[k])
    m = unfold_uv.load(a.mesh)
    print(f"{pathlib.Path(a.mesh).name}: {len(m.faces)} faces; options {' '.join(opts)}")
    cli, py, py_nr, lib = [], [], [], []
    with tempfile.TemporaryDirectory() as d:
        for _ in range(a.runs):
            rep = pathlib.Path(d) / "r.json"
            subprocess.run([a.cli, "param", a.mesh, "-o", str(pathlib.Path(d) / "o.obj"), "--report", str(rep), "-q", *opts], check=True)
            t = json.load(open(rep))["timings"]
            cli.append(t["prepare"] + t["setup"] + t["solve"])
            t0 = time.perf_counter()
            r = unfold_uv.param(m.vertices, m.faces, **kw)
            py.append(time.perf_counter() - t0)
            t = r.report["timings"]
            lib.append(t["prepare"] + t["setup"] + t["solve"])
            t0 = time.perf_counter()
            unfold_uv.param(m.vertices, m.faces, report=False, **kw)
            py_nr.append(time.perf_counter() - t0)
    med = statistics.median
    c = med(cli)
    print(f"CLI --report prepare+setup+solve       {c:.3f} s   (runs {', '.join(f'{x:.3f}' for x in cli)})")
    print(f"Python param(), report=False, wall     {med(py_nr):.3f} s   ({med(py_nr) - c:+.3f} s, {100 * (med(py_nr) / c - 1):+.1f}%)")
    print(f"Python param(), report=True, wall      {med(py):.3f} s   ({med(py) - c:+.3f} s, {100 * (med(py) / c - 1):+.1f}%)")
    print(f"  its own report prepare+setup+solve   {med(lib):.3f} s")
    print(f"target: within 5% + 20 ms of the CLI: {c * 1.05 + 0.02:.3f} s")


if __name__ == "__main__":
    main()
