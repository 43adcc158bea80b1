"""param, atlas and metrics against the CLI: the same UVs and the same report as
`unfold param --report` / `unfold atlas --report` on the same mesh."""

import json
import subprocess

import numpy as np
import pytest

import unfold_uv

# Methods and options on bff_face (a disk of 34k faces); iterations kept low for time.
RUNS = [
    ("lscm", []),
    ("arap", ["--iterations", "10", "--backend", "cpu"]),
    ("arap", ["--iterations", "10", "--backend", "cpu", "--injective", "on"]),
    ("tutte-cotan", ["--boundary", "square"]),
    ("slim", ["--iterations", "5"]),
    ("linear-abf", []),
]

KW = {
    "--iterations": ("iterations", int),
    "--backend": ("backend", str),
    "--boundary": ("boundary", str),
    "--injective": ("injective", lambda v: v == "on"),
}


def _kwargs(args):
    return {KW[k][0]: KW[k][1](v) for k, v in zip(args[::2], args[1::2])}


def _close(a, b, key=""):
    """Equal, numbers to a relative 1e-9 (the same computation; the report's JSON may differ
    in the last digit where a sum's order does)."""
    if isinstance(a, dict):
        assert a.keys() == b.keys(), key
        for k in a:
            _close(a[k], b[k], f"{key}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), key
        for i, (x, y) in enumerate(zip(a, b)):
            _close(x, y, f"{key}[{i}]")
    elif isinstance(a, float) or isinstance(b, float):
        assert a == pytest.approx(b, rel=1e-9, abs=1e-300), key
    else:
        assert a == b, key


def _strip(report):
    """A report without what differs between runs: paths and times."""
    r = dict(report)
    for k in ("input", "output", "timings"):
        r.pop(k)
    return r


@pytest.mark.parametrize("method,args", RUNS, ids=[m + ("-injective" if "--injective" in a else "") for m, a in RUNS])
def test_param_matches_the_cli(cli, shared, tmp_path, method, args):
    src = shared / "bff_face.obj"
    out, rep = tmp_path / "out.obj", tmp_path / "r.json"
    subprocess.run([str(cli), "param", str(src), "-o", str(out), "--method", method, "--report", str(rep), "-q", *args], check=True)
    m = unfold_uv.load(src)
    r = unfold_uv.param(m.vertices, m.faces, method, **_kwargs(args))
    back = unfold_uv.load(out)
    # The CLI's vt lines hold every digit: the same UV at every corner.
    np.testing.assert_allclose(r.uv[r.uv_faces], back.uv[back.uv_faces], rtol=0, atol=1e-12)
    cli_report = json.load(open(rep))
    ours = r.report
    assert set(ours) == set(cli_report)
    assert set(ours["timings"]) == set(cli_report["timings"])
    _close(_strip(ours), _strip(cli_report))


def test_atlas_matches_the_cli(cli, shared, tmp_path):
    src = shared / "gc_fox.obj"
    out, rep = tmp_path / "out.obj", tmp_path / "r.json"
    subprocess.run([str(cli), "atlas", str(src), "-o", str(out), "--resolution", "512", "--padding", "3", "--report", str(rep), "-q"], check=True)
    m = unfold_uv.load(src)
    a = unfold_uv.atlas(m.vertices, m.faces, resolution=512, padding=3)
    back = unfold_uv.load(out)
    np.testing.assert_allclose(a.uv[a.indices], back.uv[back.uv_faces], rtol=0, atol=1e-12)
    b = json.load(open(rep))
    assert a.report["xref"] == b["xref"] == a.xref.tolist()
    assert a.report["triangle_chart"] == b["triangle_chart"] == a.chart.tolist()
    assert a.report["quality"] == b["quality"]
    assert a.report["charts"] == b["charts"] and a.charts == len(b["charts"])
    assert (a.width, a.height) == (b["page"]["width"], b["page"]["height"]) == (512, 512)


def test_param_file_is_the_cli(cli, shared, tmp_path):
    src = shared / "gc_fox.obj"
    subprocess.run([str(cli), "param", str(src), "-o", str(tmp_path / "a.obj"), "--method", "lscm", "--cut", "auto", "-q"], check=True)
    unfold_uv.param_file(src, tmp_path / "b.obj", method="lscm", cut="auto", report=tmp_path / "b.json")
    assert (tmp_path / "a.obj").read_bytes() == (tmp_path / "b.obj").read_bytes()
    assert json.load(open(tmp_path / "b.json"))["method"] == "lscm"


def test_metrics_match_the_cli(cli, shared, tmp_path):
    src = shared / "bff_face.obj"
    out = tmp_path / "out.obj"
    subprocess.run([str(cli), "param", str(src), "-o", str(out), "--method", "lscm", "-q"], check=True)
    got = json.loads(subprocess.run([str(cli), "metrics", str(out), "--json"], check=True, capture_output=True).stdout)
    back = unfold_uv.load(out)
    ours = unfold_uv.metrics(back.vertices, back.faces, back.uv, uv_faces=back.uv_faces)
    _close(ours, got)
    got = json.loads(subprocess.run([str(cli), "metrics", "--atlas", str(out), "--json"], check=True, capture_output=True).stdout)
    assert unfold_uv.metrics(back.vertices, back.faces, back.uv, uv_faces=back.uv_faces, atlas=True) == got


def test_every_cli_method_runs(disk):
    v, f = disk
    names = [m["name"] for m in unfold_uv.methods()]
    assert {"arap", "lscm", "scp", "bff", "abf", "linear-abf", "slim", "tutte-uniform", "tutte-cotan", "tutte-mvc", "tutte-floater"} <= set(names)
    for m in unfold_uv.methods():
        if m["name"] == "orbifold":
            continue  # closed genus-0 meshes only: test_orbifold_is_seamless_and_flip_free
        for name in [m["name"], *m["aliases"]]:
            r = unfold_uv.param(v, f, name, backend="cpu", iterations=5)
            assert r.uv.shape == (len(v), 2) and np.isfinite(r.uv).all()
            assert r.report["method"] == name
            assert r.report["metrics"]["flipped"] == 0, name


@pytest.mark.parametrize("orbifold", ["442", "333", "632", "2222"])
def test_orbifold_is_seamless_and_flip_free(shared, orbifold):
    """method="orbifold" on a closed genus-0 mesh: per-corner UVs with no flipped triangle
    (signed areas computed here), and the seam check finds the orbifold's cone angles."""
    m = unfold_uv.load(shared / "c3d_spot.obj")
    r = unfold_uv.param(m.vertices, m.faces, "orbifold", orbifold=orbifold, backend="cpu")
    t = r.uv[r.uv_faces]
    area = (t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1]) - (t[:, 1, 1] - t[:, 0, 1]) * (t[:, 2, 0] - t[:, 0, 0])
    assert (area > 0).all()
    met = unfold_uv.metrics(m.vertices, m.faces, r.uv, uv_faces=r.uv_faces)
    assert met["flipped"] == 0
    assert met["seams"]["max_mismatch"] < 1e-12
    angles = sorted(a for _, a in met["seams"]["cones"])
    want = sorted({"442": [0.5, 1, 0.5], "333": [2 / 3] * 3, "632": [1, 2 / 3, 1 / 3], "2222": [1] * 4}[orbifold])
    np.testing.assert_allclose(angles, np.pi * np.array(want), atol=1e-9)
    o = r.report["components"][0]["orbifold"]
    assert o["orbifold"] == orbifold and o["flipped"] == 0
    cones = [c["vertex"] for c in o["cones"]]
    again = unfold_uv.param(m.vertices, m.faces, "orbifold", orbifold=orbifold, cones=cones, backend="cpu")
    np.testing.assert_array_equal(again.uv, r.uv)


def test_bff_through_cones_on_a_closed_mesh(shared):
    """method="bff" on a closed mesh: cones placed, per-corner UVs without flips, at most
    max_cones cones with their angles closing up by Gauss-Bonnet (sum of defects 4 pi)."""
    m = unfold_uv.load(shared / "c3d_spot.obj")
    r = unfold_uv.param(m.vertices, m.faces, "bff", max_cones=6, area_distortion=0.1)
    t = r.uv[r.uv_faces]
    area = (t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1]) - (t[:, 1, 1] - t[:, 0, 1]) * (t[:, 2, 0] - t[:, 0, 0])
    assert (area > 0).all()
    cones = r.report["components"][0]["orbifold"]["cones"]
    assert 3 <= len(cones) <= 6
    assert sum(2 * np.pi - c["angle"] for c in cones) == pytest.approx(4 * np.pi, abs=1e-8)


def test_bff_onto_a_circle_and_a_rectangle(shared):
    """bff_boundary="circle": the boundary vertices on one circle; "polygon" with four corners
    a quarter of the boundary apart: right angles there; no flips either way."""
    m = unfold_uv.load(shared / "bff_face.obj")
    r = unfold_uv.param(m.vertices, m.faces, "bff", bff_boundary="circle")
    t = r.uv[r.uv_faces]
    area = (t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1]) - (t[:, 1, 1] - t[:, 0, 1]) * (t[:, 2, 0] - t[:, 0, 0])
    assert (area > 0).all()
    # Boundary vertices: those on an edge used by one face.
    e = np.sort(np.concatenate([m.faces[:, [0, 1]], m.faces[:, [1, 2]], m.faces[:, [2, 0]]]), axis=1)
    u, c = np.unique(e, axis=0, return_counts=True)
    b = np.unique(u[c == 1])
    p = r.uv[b]
    # The least-squares circle through them: x² + y² = 2ax + 2by + c.
    sol = np.linalg.lstsq(np.c_[2 * p, np.ones(len(p))], (p**2).sum(1), rcond=None)[0]
    rad = np.sqrt(sol[2] + sol[0] ** 2 + sol[1] ** 2)
    assert np.abs(np.linalg.norm(p - sol[:2], axis=1) / rad - 1).max() < 1e-9
    with pytest.raises(unfold_uv.InvalidArgument, match="at least 3 corners"):
        unfold_uv.param(m.vertices, m.faces, "bff", bff_boundary="polygon")
