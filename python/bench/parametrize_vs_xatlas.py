"""unfold_uv.parametrize against xatlas.parametrize (0.0.11) at their defaults, in one run:
seconds, charts and packing efficiency (summed UV area over the UVs' bounding box).

    python bench/parametrize_vs_xatlas.py [MESH.obj ...]
"""

import pathlib
import sys
import time

import numpy as np

import unfold_uv

SHARED = pathlib.Path(__file__).resolve().parents[2].parent / "shared" / "meshes"


def efficiency(uv, f):
    t = uv.astype(np.float64)[f]
    a = 0.5 * np.abs((t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1]) - (t[:, 2, 0] - t[:, 0, 0]) * (t[:, 1, 1] - t[:, 0, 1])).sum()
    ext = uv.max(0) - uv.min(0)
    return a / (ext[0] * ext[1])


def main():
    import xatlas

    paths = sys.argv[1:] or [str(SHARED / "igl_armadillo.obj"), str(SHARED / "bff_kitten.obj")]
    for p in paths:
        m = unfold_uv.load(p)
        v, f = m.vertices, m.faces
        for name, lib in (("unfold_uv", unfold_uv), ("xatlas", xatlas)):
            t0 = time.perf_counter()
            vm, ii, uv = lib.parametrize(v, f)
            t = time.perf_counter() - t0
            q = unfold_uv.metrics(v, f, uv, uv_faces=ii, atlas=True)
            print(f"{pathlib.Path(p).name:22s} {len(f):7d} faces  {name:9s} {t:8.2f} s  charts {q['charts']:5d}  efficiency {efficiency(uv, ii):.3f}  overlaps {q['overlaps']}", flush=True)


if __name__ == "__main__":
    main()
