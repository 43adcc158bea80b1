"""unfold_uv.parametrize against xatlas.parametrize (0.0.11) at their defaults, in one run, on
the B–D meshes of the shared corpus (or the meshes given): both results through the same
checks (tests/checks.py: shapes, dtypes, ranges, every input face once), seconds (each call
alone, loading excluded; median of RUNS, interleaved), charts, flipped triangles and overlaps
(unfold's exact judgement, ``metrics(atlas=True)``, applied to both) and packing efficiency
(summed UV area over the UVs' bounding box). Prints a Markdown table.

    python python/bench/parametrize_vs_xatlas.py [MESH.obj ...]     (RUNS=3 by default)
"""

import os
import pathlib
import statistics
import sys
import time

import numpy as np

import unfold_uv

HERE = pathlib.Path(__file__).resolve()
SHARED = HERE.parents[2].parent / "shared" / "meshes"
sys.path.insert(0, str(HERE.parents[1] / "tests"))
from checks import check_parametrize  # noqa: E402


def efficiency(uv, f):
    t = uv.astype(np.float64)[f]
    a = 0.5 * np.abs((t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1]) - (t[:, 2, 0] - t[:, 0, 0]) * (t[:, 1, 1] - t[:, 0, 1])).sum()
    ext = uv.max(0) - uv.min(0)
    return a / (ext[0] * ext[1])


def corpus():
    rows = []
    for line in open(SHARED / "MANIFEST.md"):
        cells = [c.strip() for c in line.split("|")]
        if len(cells) > 3 and cells[1].endswith(".obj") and cells[2][:1] in "BCD":
            rows.append(str(SHARED / cells[1]))
    return rows


def main():
    import xatlas

    runs = int(os.environ.get("RUNS", "3"))
    paths = sys.argv[1:] or corpus()
    print("| mesh | faces | unfold_uv s | xatlas s | ratio | charts unfold / xatlas | flipped unfold / xatlas | overlaps unfold / xatlas | efficiency unfold / xatlas |")
    print("|---|---|---|---|---|---|---|---|---|")
    for p in paths:
        m = unfold_uv.load(p)
        v, f = m.vertices, m.faces
        times = {"unfold_uv": [], "xatlas": []}
        out = {}
        for _ in range(runs):
            for name, lib in (("unfold_uv", unfold_uv), ("xatlas", xatlas)):
                t0 = time.perf_counter()
                out[name] = lib.parametrize(v, f)
                times[name].append(time.perf_counter() - t0)
        q = {}
        for name, r in out.items():
            check_parametrize(r, v, f)
            vm, ii, uv = r
            q[name] = unfold_uv.metrics(v, f, uv, uv_faces=ii, atlas=True)
            q[name]["eff"] = efficiency(uv, ii)
        tu, tx = statistics.median(times["unfold_uv"]), statistics.median(times["xatlas"])
        u, x = q["unfold_uv"], q["xatlas"]
        print(
            f"| {pathlib.Path(p).stem} | {len(f)} | {tu:.2f} | {tx:.2f} | {tx / tu:.1f}× | {u['charts']} / {x['charts']} | "
            f"{u['flipped']} / {x['flipped']} | {u['overlaps']} / {x['overlaps']} | {u['eff']:.4f} / {x['eff']:.4f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
