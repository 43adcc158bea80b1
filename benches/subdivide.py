#!/usr/bin/env python3
"""Midpoint-subdivides a triangle OBJ (each triangle into four; edge midpoints shared), for the
memory benchmark's ~1M-face meshes. Usage: subdivide.py IN.obj OUT.obj [TIMES]."""
import sys
import numpy as np


def read_obj(path):
    v, f = [], []
    with open(path) as fh:
        for line in fh:
            p = line.split()
            if not p:
                continue
            if p[0] == "v":
                v.append([float(x) for x in p[1:4]])
            elif p[0] == "f":
                idx = [int(c.split("/")[0]) for c in p[1:]]
                idx = [i - 1 if i > 0 else len(v) + i for i in idx]
                for k in range(1, len(idx) - 1):
                    f.append([idx[0], idx[k], idx[k + 1]])
    return np.array(v), np.array(f, dtype=np.int64)


def subdivide(v, f):
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    key = np.sort(e, axis=1)
    uniq, inv = np.unique(key, axis=0, return_inverse=True)
    inv = inv.reshape(-1)
    mid = 0.5 * (v[uniq[:, 0]] + v[uniq[:, 1]])
    n, m = len(v), len(f)
    m01, m12, m20 = (n + inv[i * m:(i + 1) * m] for i in range(3))
    a, b, c = f[:, 0], f[:, 1], f[:, 2]
    nf = np.concatenate([
        np.stack([a, m01, m20], 1), np.stack([m01, b, m12], 1),
        np.stack([m20, m12, c], 1), np.stack([m01, m12, m20], 1)])
    return np.concatenate([v, mid]), nf


def main():
    src, dst = sys.argv[1], sys.argv[2]
    times = int(sys.argv[3]) if len(sys.argv) > 3 else 1
    v, f = read_obj(src)
    for _ in range(times):
        v, f = subdivide(v, f)
    with open(dst, "w") as out:
        out.write(f"# {src} midpoint-subdivided {times} time(s): {len(v)} vertices, {len(f)} faces\n")
        np.savetxt(out, v, fmt="v %.17g %.17g %.17g")
        np.savetxt(out, f + 1, fmt="f %d %d %d")


if __name__ == "__main__":
    main()
