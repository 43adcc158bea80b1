"""How long an atlas goes between progress callbacks, per stage, on a large mesh: the bound on
how late Ctrl-C (or a cancelling callback) takes effect.

    python bench/progress_gaps.py [MESH.obj] [--subdivide K]

Default: c3d_igea (268,686 faces) midpoint-subdivided once (1.07M faces). Prints each stage's
calls and its longest gap (the time from the previous callback to this stage's callback), then
the time from a Ctrl-C (at 40% of the run) to the KeyboardInterrupt.
"""

import _thread
import argparse
import pathlib
import threading
import time

import numpy as np

import unfold_uv

SHARED = pathlib.Path(__file__).resolve().parents[2].parent / "shared" / "meshes"


def subdivide(v, f):
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    uniq, inv = np.unique(e, axis=0, return_inverse=True)
    mid = len(v) + inv.reshape(-1).reshape(3, -1).T
    v2 = np.concatenate([v, v[uniq].mean(axis=1)])
    a, b, c = f.T
    ab, bc, ca = mid.T
    return v2, np.concatenate([np.stack(x, 1) for x in ([a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca])])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mesh", nargs="?", default=str(SHARED / "c3d_igea.obj"))
    ap.add_argument("--subdivide", type=int, default=1)
    a = ap.parse_args()
    m = unfold_uv.load(a.mesh)
    v, f = m.vertices, m.faces.astype(np.int64)
    for _ in range(a.subdivide):
        v, f = subdivide(v, f)
    print(f"{pathlib.Path(a.mesh).name} x{a.subdivide}: {len(f)} faces")
    calls = []
    t0 = time.perf_counter()
    calls.append(("start", 0, 0, t0))
    r = unfold_uv.atlas(v, f, report=False, progress=lambda s, d, t: calls.append((s, d, t, time.perf_counter())))
    t1 = time.perf_counter()
    calls.append(("end", 0, 0, t1))
    print(f"atlas {t1 - t0:.2f} s, {r.charts} charts, {len(calls) - 2} callbacks")
    stats = {}
    for prev, cur in zip(calls, calls[1:]):
        s = stats.setdefault(cur[0], [0, 0.0, None])
        s[0] += 1
        gap = cur[3] - prev[3]
        if gap > s[1]:
            s[1], s[2] = gap, f"{prev[0]} {prev[1]}/{prev[2]} -> {cur[0]} {cur[1]}/{cur[2]}"
    print(f"{'stage':14s} {'calls':>6s} {'longest gap':>12s}  where")
    for k, (n, g, where) in stats.items():
        print(f"{k:14s} {n:6d} {g:11.3f}s  {where}")
    for share in (0.1, 0.4, 0.8):
        at = share * (t1 - t0)
        timer = threading.Timer(at, _thread.interrupt_main)
        s = time.perf_counter()
        timer.start()
        try:
            unfold_uv.atlas(v, f, report=False)
            print("no KeyboardInterrupt")
        except KeyboardInterrupt:
            print(f"Ctrl-C at {at:.2f} s ({share:.0%}): KeyboardInterrupt {time.perf_counter() - s - at:.3f} s later")
        timer.join()


if __name__ == "__main__":
    main()
