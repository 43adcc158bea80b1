#!/usr/bin/env python3
r"""Reference texture-atlas generation by third-party tools, for comparison with unfold.

Usage (from bench scripts, one mesh per process):
  python3 benches/atlas_ref.py --tool xatlas|xatlas-scaled|bpy MESH.obj OUT.obj \
      [--resolution 1024] [--padding 2] [--json OUT.json]

Tools: `xatlas` (PyPI xatlas 0.0.11, Atlas API, default ChartOptions), `xatlas-scaled`
(same after uniformly scaling positions to mean triangle area 1, because xatlas's
thresholds are absolute), `bpy` (Blender-as-a-module, uv.smart_project with default
angle limit and island_margin = PADDING/RESOLUTION as a fraction of UV space).
Writes OUT.obj (atomically) with the input positions in input order, the tool's UVs
(uniform scale: xatlas texels divided by max(width, height); Blender's [0,1] space)
and one `f v/vt` line per input triangle in input order (dropped triangles omitted).
Prints a one-line summary; --json writes timings, chart counts, dropped faces and
order mismatches.  Only the tool's own call (add_mesh+generate / smart_project) is timed.
"""
import argparse
import json
import os
import sys
import time

import numpy as np


def load_obj(path):
    """v/f lines only; fan-triangulates polygons, keeps file order; negative indices relative."""
    verts, tris = [], []
    with open(path) as fh:
        for line in fh:
            tok = line.split()
            if not tok:
                continue
            if tok[0] == "v":
                verts.append(tok[1:4])
            elif tok[0] == "f":
                idx = [int(t.split("/")[0]) for t in tok[1:]]
                idx = [i - 1 if i > 0 else len(verts) + i for i in idx]
                tris.extend((idx[0], idx[k], idx[k + 1]) for k in range(1, len(idx) - 1))
    V = np.array(verts, dtype=np.float64).reshape(-1, 3)
    F = np.array(tris, dtype=np.int64).reshape(-1, 3)
    if len(F) and (F.min() < 0 or F.max() >= len(V)):
        sys.exit(f"{path}: face index out of range")
    return V, F


def match_faces(F, corners):
    """Map output triangles (given by their input-vertex corners) to input triangles.
    Returns (face_of_output, order_mismatches); face_of_output[i] = -1 if unmatched."""
    m = min(len(F), len(corners))
    face_of = np.full(len(corners), -1, dtype=np.int64)
    same = np.zeros(len(corners), dtype=bool)
    same[:m] = (corners[:m] == F[:m]).all(axis=1)
    face_of[same] = np.nonzero(same)[0]
    bad = np.nonzero(~same)[0]
    if len(bad):  # fall back to matching by vertex triple, up to rotation
        canon = lambda t: tuple(np.roll(t, -int(np.argmin(t))))
        lookup = {}
        for f in np.setdiff1d(np.arange(len(F)), face_of[same]):
            lookup.setdefault(canon(F[f]), []).append(f)
        for i in bad:
            cand = lookup.get(canon(corners[i]))
            if cand:
                face_of[i] = cand.pop(0)
    return face_of, int(len(bad))


def run_xatlas(V, F, res, pad, scaled):
    import xatlas
    scale = 1.0
    if scaled:
        area = 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)
        scale = 1.0 / np.sqrt(area.mean())
    pos = np.ascontiguousarray(V * scale, dtype=np.float32)
    ind = np.ascontiguousarray(F, dtype=np.uint32)
    co, po = xatlas.ChartOptions(), xatlas.PackOptions()
    po.resolution, po.padding = res, pad
    atlas = xatlas.Atlas()
    t0 = time.perf_counter()
    atlas.add_mesh(pos, ind)
    atlas.generate(chart_options=co, pack_options=po)
    secs = time.perf_counter() - t0
    vmap, out_idx, uv = atlas[0]          # uv already divided by width/height
    w, h = atlas.width, atlas.height
    uv = uv.astype(np.float64) * np.array([w, h]) / max(w, h)
    T = out_idx.reshape(-1, 3).astype(np.int64)
    face_of, mism = match_faces(F, vmap.astype(np.int64)[T])
    charted = np.zeros(len(F), dtype=bool)
    for c in range(atlas.get_mesh_chart_count(0)):
        charted[np.asarray(atlas.get_mesh_chart(0, c).faces, dtype=np.int64)] = True
    face_uv = np.full((len(F), 3), -1, dtype=np.int64)
    ok = face_of >= 0
    face_uv[face_of[ok]] = T[ok]
    face_uv[~charted] = -1                 # faces xatlas ignored (not in any chart)
    return dict(seconds=secs, charts=int(atlas.chart_count), atlas_width=int(w),
                atlas_height=int(h), atlas_count=int(atlas.atlas_count),
                utilization=float(atlas.utilization), order_mismatches=mism,
                position_scale=float(scale),
                uv=uv, face_uv=face_uv)


def run_bpy(V, F, res, pad):
    import bpy
    return run_bpy_op(V, F, lambda: bpy.ops.uv.smart_project(island_margin=pad / res,
                                                              margin_method="FRACTION"))


def run_bpy_op(V, F, op):
    """Builds the mesh in Blender, selects everything in edit mode, times `op()` (a UV operator)
    and reads the UVs back, welded per vertex and identical UV (Blender's own island notion)."""
    import bpy
    import bmesh
    from bpy_extras.bmesh_utils import bmesh_linked_uv_islands
    bpy.ops.wm.read_factory_settings(use_empty=True)
    for ob in list(bpy.data.objects):
        bpy.data.objects.remove(ob, do_unlink=True)
    me = bpy.data.meshes.new("ref")
    me.vertices.add(len(V))
    me.vertices.foreach_set("co", V.astype(np.float32).ravel())
    me.loops.add(3 * len(F))
    me.loops.foreach_set("vertex_index", F.astype(np.int32).ravel())
    me.polygons.add(len(F))
    me.polygons.foreach_set("loop_start", np.arange(0, 3 * len(F), 3, dtype=np.int32))
    me.update(calc_edges=True)
    ob = bpy.data.objects.new("ref", me)
    bpy.context.scene.collection.objects.link(ob)
    bpy.context.view_layer.objects.active = ob
    ob.select_set(True)
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.select_all(action="SELECT")
    t0 = time.perf_counter()
    op()
    secs = time.perf_counter() - t0
    bm = bmesh.from_edit_mesh(me)
    islands = len(bmesh_linked_uv_islands(bm, bm.loops.layers.uv.active))
    bpy.ops.object.mode_set(mode="OBJECT")
    n = len(me.polygons)
    start, total = np.empty(n, np.int32), np.empty(n, np.int32)
    me.polygons.foreach_get("loop_start", start)
    me.polygons.foreach_get("loop_total", total)
    lv = np.empty(len(me.loops), np.int32)
    me.loops.foreach_get("vertex_index", lv)
    luv = np.empty(2 * len(me.loops), np.float32)
    me.uv_layers.active.data.foreach_get("uv", luv)
    luv = luv.reshape(-1, 2).astype(np.float64)
    tri = np.flatnonzero(total == 3)
    corners = lv[start[tri, None] + np.arange(3)].astype(np.int64)
    face_of, mism = match_faces(F, corners)
    keys = np.column_stack([lv.astype(np.float64), luv])
    uniq, loop_vt = np.unique(keys, axis=0, return_inverse=True)
    face_uv = np.full((len(F), 3), -1, dtype=np.int64)
    ok = face_of >= 0
    face_uv[face_of[ok]] = loop_vt.ravel()[start[tri[ok], None] + np.arange(3)]
    return dict(seconds=secs, charts=None, uv_islands=islands, atlas_width=None,
                atlas_height=None, utilization=None, order_mismatches=mism + int(n - len(tri)),
                uv=uniq[:, 1:], face_uv=face_uv, blender=bpy.app.version_string)


def write_obj(path, V, F, uv, face_uv):
    keep = (face_uv >= 0).all(axis=1)
    idx = np.nonzero(keep)[0]
    Fv = F[idx] + 1
    Ft = face_uv[idx] + 1
    tmp = path + ".tmp"
    with open(tmp, "w") as fh:
        fh.write(f"# atlas_ref.py: {len(V)} v, {len(uv)} vt, {len(idx)} f\n")
        np.savetxt(fh, V, fmt="v %.9g %.9g %.9g")
        np.savetxt(fh, uv, fmt="vt %.9g %.9g")
        np.savetxt(fh, np.column_stack([Fv[:, 0], Ft[:, 0], Fv[:, 1], Ft[:, 1], Fv[:, 2], Ft[:, 2]]),
                   fmt="f %d/%d %d/%d %d/%d")
    os.replace(tmp, path)
    return int((~keep).sum())


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tool", required=True, choices=["xatlas", "xatlas-scaled", "bpy"])
    ap.add_argument("mesh")
    ap.add_argument("out")
    ap.add_argument("--resolution", type=int, default=1024)
    ap.add_argument("--padding", type=int, default=2)
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    V, F = load_obj(a.mesh)
    if a.tool == "bpy":
        r = run_bpy(V, F, a.resolution, a.padding)
    else:
        r = run_xatlas(V, F, a.resolution, a.padding, a.tool == "xatlas-scaled")
    dropped = write_obj(a.out, V, F, r.pop("uv"), r.pop("face_uv"))
    rep = dict(tool=a.tool, mesh=os.path.basename(a.mesh), faces=len(F), vertices=len(V),
               seconds=r.pop("seconds"), threads=os.cpu_count(), charts=r.pop("charts"),
               atlas_width=r.pop("atlas_width"), atlas_height=r.pop("atlas_height"),
               dropped_faces=dropped, order_mismatches=r.pop("order_mismatches"),
               utilization=r.pop("utilization"), resolution=a.resolution, padding=a.padding, **r)
    if a.json:
        with open(a.json + ".tmp", "w") as fh:
            json.dump(rep, fh, indent=1)
        os.replace(a.json + ".tmp", a.json)
    print(f"{a.tool} {rep['mesh']}: {len(F)} tris, {rep['seconds']:.3f}s, threads={rep['threads']}, "
          + (f"charts={rep['charts']}, " if rep["charts"] is not None else f"uv_islands={rep['uv_islands']}, ")
          + f"atlas={rep['atlas_width']}x{rep['atlas_height']}, dropped={dropped}, "
          + f"order_mismatches={rep['order_mismatches']}")


if __name__ == "__main__":
    main()
