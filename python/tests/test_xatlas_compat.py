"""parametrize, Atlas and export against xatlas-python 0.0.11: one checker for both."""

import warnings

import numpy as np
import pytest

import unfold_uv
from checks import check_parametrize, efficiency, flips, overlaps

xatlas = pytest.importorskip("xatlas")

MESHES = ["gc_fox", "gp_bunny_tutte", "c3d_spot"]


@pytest.mark.parametrize("name", MESHES)
def test_both_pass_the_same_checks(mesh, name):
    v, f = mesh(name)
    for lib in (xatlas, unfold_uv):
        check_parametrize(lib.parametrize(v, f), v, f)


@pytest.mark.parametrize("name", ["gc_fox", "c3d_spot"])
def test_no_flips_and_no_overlaps(mesh, name):
    v, f = mesh(name)
    vm, ii, uv = unfold_uv.parametrize(v, f)
    assert flips(uv, ii) == 0
    assert overlaps(uv, ii) == 0
    # The library's own exact judgement agrees.
    q = unfold_uv.metrics(v, f, uv, uv_faces=ii, atlas=True)
    assert q["flipped"] == 0 and q["overlaps"] == 0 and q["missing"] == 0


# Measured: unfold packs tighter than xatlas at their defaults on each of these.
@pytest.mark.parametrize("name", MESHES)
def test_efficiency_at_least_xatlas(mesh, name):
    v, f = mesh(name)
    _, ii, uv = unfold_uv.parametrize(v, f)
    _, xi, xuv = xatlas.parametrize(v, f)
    assert efficiency(uv, ii) >= efficiency(xuv, xi)


def test_dtypes_and_orders_are_taken(disk):
    v, f = disk
    base = unfold_uv.parametrize(v, f)
    for vv, ff in [
        (v.astype(np.float32), f.astype(np.int32)),
        (np.asfortranarray(v), np.asfortranarray(f)),
        (v, f.astype(np.uint32)),
        (v.tolist(), f.tolist()),
    ]:
        r = unfold_uv.parametrize(vv, ff)
        check_parametrize(r, v, f)
        if np.asarray(vv).dtype == np.float64:
            for a, b in zip(r, base):
                np.testing.assert_array_equal(a, b)


def test_pack_options_resolution_and_padding(disk):
    v, f = disk
    for res in (256, 512):
        for pad in (0, 4):
            po = unfold_uv.PackOptions()
            po.resolution, po.padding = res, pad
            a = unfold_uv.Atlas()
            a.add_mesh(v, f)
            a.generate(pack_options=po)
            assert max(a.width, a.height) == res
            _, ii, uv = a[0]
            # Charts keep padding + 1 (bilinear) texels from the page's edge.
            margin = (pad + 1) / res
            assert uv.min() >= margin - 1e-6 and uv.max() <= 1 - margin + 1e-6
    # xatlas's own option objects are taken too.
    po = xatlas.PackOptions()
    po.resolution = 300
    a = unfold_uv.Atlas()
    a.add_mesh(v, f)
    a.generate(chart_options=xatlas.ChartOptions(), pack_options=po)
    assert max(a.width, a.height) == 300


def test_option_classes_mirror_xatlas():
    for ours, theirs in [(unfold_uv.ChartOptions(), xatlas.ChartOptions()), (unfold_uv.PackOptions(), xatlas.PackOptions())]:
        names = {k for k in dir(theirs) if not k.startswith("_")}
        assert names == set(type(ours).__slots__)
        for k in names:
            assert getattr(ours, k) == pytest.approx(getattr(theirs, k)), k
        with pytest.raises(AttributeError):
            ours.no_such_option = 1


def test_atlas_of_several_meshes(mesh):
    meshes = [mesh("gc_fox"), mesh("gc_cat_head")]
    ours, theirs = unfold_uv.Atlas(), xatlas.Atlas()
    for v, f in meshes:
        ours.add_mesh(v, f)
        theirs.add_mesh(v, f)
    ours.generate()
    theirs.generate()
    assert ours.mesh_count == theirs.mesh_count == len(ours) == 2
    assert ours.chart_count > 0 and 0 < ours.utilization <= 1
    assert ours.width > 0 and ours.height > 0
    all_uv = []
    for i, (v, f) in enumerate(meshes):
        check_parametrize(ours[i], v, f)
        check_parametrize(theirs[i], v, f)
        all_uv.append(ours[i][2][ours[i][1]])
    # The meshes share one page without overlapping.
    uv = np.concatenate([u.reshape(-1, 2) for u in all_uv])
    tris = np.arange(len(uv)).reshape(-1, 3)
    assert overlaps(uv, tris) == 0
    with pytest.raises(IndexError):
        ours[2]


def test_export_writes_what_xatlas_writes(tmp_path, disk):
    v, f = disk
    vm, ii, uv = unfold_uv.parametrize(v, f)
    n = np.tile([0.0, 0.0, 1.0], (len(vm), 1))
    for args in [(v[vm], ii, uv), (v[vm], ii, uv, n), (v, f)]:
        unfold_uv.export(tmp_path / "a.obj", *args)
        xatlas.export(str(tmp_path / "b.obj"), *[np.asarray(a, dtype=np.uint32 if a.dtype.kind in "iu" else np.float32) for a in args])

        def parse(p):
            rows = [line.split() for line in open(p) if line.strip()]
            return [(r[0], [float(x) for x in r[1:]] if r[0] != "f" else r[1:]) for r in rows]

        a, b = parse(tmp_path / "a.obj"), parse(tmp_path / "b.obj")
        assert [k for k, _ in a] == [k for k, _ in b]
        for (k, x), (_, y) in zip(a, b):
            if k == "f":
                assert x == y
            else:
                np.testing.assert_allclose(x, y, rtol=1e-5, atol=1e-6)
    # The file loads back through unfold's reader with the same UVs per corner.
    unfold_uv.export(tmp_path / "c.obj", v[vm], ii, uv)
    m = unfold_uv.load(tmp_path / "c.obj")
    np.testing.assert_allclose(m.uv[m.uv_faces], uv[ii], atol=1e-6)


def test_chart_size_bounds_are_used_and_other_chart_options_warn(disk):
    v, f = disk
    tri = v[f]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    co = unfold_uv.ChartOptions()
    co.max_chart_area = area.sum() / 5
    a = unfold_uv.Atlas()
    a.add_mesh(v, f)
    a.generate(chart_options=co)
    assert a.chart_count >= 5
    # Each chart's 3D area, from the faces unfold put in it, within the bound.
    r = unfold_uv.atlas(v, f, max_chart_area=co.max_chart_area, report=False)
    per_chart = np.bincount(r.chart, weights=area)
    assert per_chart.max() <= co.max_chart_area * (1 + 1e-9)
    # xatlas's own defaults warn of nothing; a cost weight set warns and is ignored.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        unfold_uv.parametrize(v, f, chart_options=xatlas.ChartOptions())
    co = unfold_uv.ChartOptions()
    co.roundness_weight = 1.0
    with pytest.warns(UserWarning, match="roundness_weight"):
        unfold_uv.parametrize(v, f, chart_options=co)
    co = unfold_uv.ChartOptions()
    co.max_chart_area = -1.0
    with pytest.raises(unfold_uv.InvalidArgument, match="max_chart_area"):
        unfold_uv.parametrize(v, f, chart_options=co)
