"""The GIL is released during the work, and Ctrl-C stops an atlas at its next report."""

import _thread
import threading
import time

import numpy as np

import unfold_uv


def subdivide(v, f):
    """Midpoint subdivision: 4 faces per face."""
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    uniq, inv = np.unique(e, axis=0, return_inverse=True)
    inv = inv.reshape(-1)
    mid = len(v) + inv.reshape(3, -1).T
    v2 = np.concatenate([v, v[uniq].mean(axis=1)])
    a, b, c = f.T
    ab, bc, ca = mid.T
    f2 = np.concatenate([np.stack([a, ab, ca], 1), np.stack([ab, b, bc], 1), np.stack([ca, bc, c], 1), np.stack([ab, bc, ca], 1)])
    return v2, f2


def test_gil_is_released(mesh):
    v, f = mesh("bff_spothead")
    ticks = []
    stop = threading.Event()

    def tick():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.005)

    t = threading.Thread(target=tick)
    t.start()
    t0 = time.perf_counter()
    unfold_uv.atlas(v, f, report=False)
    t1 = time.perf_counter()
    stop.set()
    t.join()
    during = [x for x in ticks if t0 < x < t1]
    # A thread holding the GIL throughout would leave no tick inside the call.
    assert len(during) >= 0.3 * (t1 - t0) / 0.005


def test_ctrl_c_stops_an_atlas(mesh):
    v, f = subdivide(*mesh("c3d_spot"))
    v, f = subdivide(v, f)  # 94k faces
    seen = []
    unfold_uv.atlas(v, f, report=False, progress=lambda *p: seen.append(p))
    last = seen[-1]
    assert last == ("pack", 1, 1), last
    # Interrupted a third of the way through the stages' reports: the KeyboardInterrupt comes
    # from inside the call (the atlas never reached its last report), not after it returned.
    # (How soon it stops is measured by python/bench/progress_gaps.py, not asserted here.)
    calls = []

    def progress(stage, done, total):
        calls.append((stage, done, total))
        if len(calls) == 3:
            _thread.interrupt_main()

    try:
        unfold_uv.atlas(v, f, report=False, progress=progress)
        raise AssertionError("no KeyboardInterrupt")
    except KeyboardInterrupt:
        pass
    assert calls and calls[-1] != ("pack", 1, 1), calls[-3:]
