#!/usr/bin/env python3
"""Blender's single-island unwraps (PyPI `bpy`): Angle Based (ABF++), Minimum Stretch, Conformal.

Usage: python3 benches/unwrap_ref.py --method angle-based|minimum-stretch|conformal MESH.obj OUT.obj
                                     [--json OUT.json]
Times the `bpy.ops.uv.unwrap` call alone (on a disk mesh: one island; the call includes
Blender's packing of that island) with margin 0 and Blender's other defaults, and writes the
mesh with the UVs (as atlas_ref.py does) for `unfold metrics` or slim_ref.py to judge.
"""
import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from atlas_ref import load_obj, run_bpy_op, write_obj  # noqa: E402

METHODS = {"angle-based": "ANGLE_BASED", "minimum-stretch": "MINIMUM_STRETCH",
           "conformal": "CONFORMAL"}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--method", required=True, choices=sorted(METHODS))
    ap.add_argument("mesh")
    ap.add_argument("out")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    import bpy
    V, F = load_obj(a.mesh)
    r = run_bpy_op(V, F, lambda: bpy.ops.uv.unwrap(method=METHODS[a.method], margin=0.0))
    dropped = write_obj(a.out, V, F, r.pop("uv"), r.pop("face_uv"))
    r.update(mesh=a.mesh, method=a.method, faces=int(len(F)), dropped_faces=dropped)
    text = json.dumps(r)
    if a.json:
        with open(a.json, "w") as fh:
            fh.write(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
