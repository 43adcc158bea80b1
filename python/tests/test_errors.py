"""Errors: array checks (ValueError naming the array), the Error hierarchy and its attributes,
cancellation."""

import numpy as np
import pytest

import unfold_uv


def test_array_checks_name_the_array(disk):
    v, f = disk
    cases = [
        (lambda: unfold_uv.parametrize(v[:, :2], f), "positions: expected shape (N, 3), got shape (469, 2)"),
        (lambda: unfold_uv.parametrize(v, f[:, :2]), "indices: expected shape (F, 3)"),
        (lambda: unfold_uv.param(v[None], f), "vertices: expected shape (N, 3), got shape (1, 469, 3)"),
        (lambda: unfold_uv.param(v.astype(np.int64), f), "vertices: expected dtype float32 or float64, got int64"),
        (lambda: unfold_uv.param(v, f.astype(np.float64)), "faces: expected an integer dtype"),
        (lambda: unfold_uv.param(v, f.astype(np.int16)), "faces: expected an integer dtype (int32 or int64), got int16"),
        (lambda: unfold_uv.atlas(v, f[:0]), "faces: no faces"),
        (lambda: unfold_uv.metrics(v, f, np.zeros((3, 2))), "uv: expected 469 rows (one per vertex), got 3"),
        (lambda: unfold_uv.param(v, f, method="nope"), "unknown method 'nope'"),
        (lambda: unfold_uv.param(v, f, backend="tpu"), 'backend: unknown value "tpu" (one of: cpu, gpu, auto)'),
        (lambda: unfold_uv.atlas(v, f, max_angle=200), "--max-angle must be in (0, 180]"),
        (lambda: unfold_uv.param(v, f, tol=-1), "tol must be >= 0"),
        (lambda: unfold_uv.parametrize(v, f, normals=v[:5]), "normals: expected 469 rows"),
    ]
    for call, text in cases:
        with pytest.raises(ValueError) as e:
            call()
        assert isinstance(e.value, unfold_uv.InvalidArgument)
        assert text in str(e.value), (text, str(e.value))
    bad = v.copy()
    bad[7, 2] = np.nan
    with pytest.raises(ValueError, match=r"vertices: row 7 has a NaN or infinite coordinate"):
        unfold_uv.atlas(bad, f)
    g = f.copy()
    g[5, 2] = len(v)
    with pytest.raises(ValueError, match=r"faces: index 469 at \[5, 2\] is out of range \(vertices has 469 rows\)"):
        unfold_uv.param(v, g)
    g[5, 2] = -3
    with pytest.raises(ValueError, match=r"faces: index -3 at \[5, 2\]"):
        unfold_uv.atlas(v, g)
    with pytest.raises(TypeError if False else ValueError, match="expected a numpy array"):
        unfold_uv._unfold.atlas(v, "faces")


def test_limits_refuse_before_work(disk):
    v, f = disk
    with pytest.raises(unfold_uv.LimitError) as e:
        unfold_uv.atlas(v, f, max_faces=100)
    assert isinstance(e.value, ValueError)
    assert (e.value.value, e.value.limit, e.value.option) == (len(f), 100, "--max-faces")
    assert str(e.value) == "faces: 864 is over the limit of 100 (raise it with max_faces= (--max-faces))"
    with pytest.raises(unfold_uv.LimitError, match="planned memory"):
        unfold_uv.param(v, f, max_memory=1000)


def test_mesh_error_of_a_broken_obj(tmp_path):
    p = tmp_path / "broken.obj"
    p.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n# comment\nf 1 2 3\nf 1 3 9\n")
    with pytest.raises(unfold_uv.MeshError) as e:
        unfold_uv.load(p)
    err = e.value
    assert isinstance(err, unfold_uv.Error) and isinstance(err, ValueError)
    assert err.kind == "index_out_of_range"
    assert err.line == 6 and err.face == 1 and err.path == str(p)
    assert str(err).startswith(f"{p}:6: vertex index 9 out of range")


def test_mesh_error_of_a_closed_mesh_names_a_face(mesh):
    v, f = mesh("c3d_spot")
    with pytest.raises(unfold_uv.MeshError) as e:
        unfold_uv.param(v, f, method="lscm")
    assert e.value.kind == "closed" and e.value.face == 0 and e.value.line is None
    # Cut to a disk first, it unwraps.
    r = unfold_uv.param(v, f, method="lscm", cut="auto")
    assert len(r.uv) > len(v) and r.uv_faces.shape == f.shape
    np.testing.assert_array_equal(r.xref[r.uv_faces], f)


def test_parse_io_and_confined_errors(tmp_path):
    p = tmp_path / "bad.ply"
    p.write_text("ply\nformat ascii 1.0\nelement vertex x\n")
    with pytest.raises(unfold_uv.ParseError) as e:
        unfold_uv.load(p)
    assert e.value.path == str(p) and e.value.line == 3
    with pytest.raises(unfold_uv.IoError) as e:
        unfold_uv.load(tmp_path / "missing.obj")
    assert isinstance(e.value, OSError) and e.value.errno == 2 and e.value.path == str(tmp_path / "missing.obj")
    (tmp_path / "outside.mtl").write_text("newmtl a\n")
    sub = tmp_path / "sub"
    sub.mkdir()
    q = sub / "m.obj"
    q.write_text("mtllib ../outside.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(unfold_uv.ConfinedError) as e:
        unfold_uv.load(q)
    assert e.value.reference == "../outside.mtl"
    assert unfold_uv.load(q, allow_outside_paths=True).faces.shape == (1, 3)


def test_progress_false_cancels(disk, mesh):
    v, f = mesh("c3d_spot")
    seen = []

    def stop_at_parameterize(stage, done, total):
        seen.append((stage, done, total))
        return stage != "parameterize" or done == 0

    with pytest.raises(unfold_uv.Cancelled):
        unfold_uv.atlas(v, f, progress=stop_at_parameterize)
    assert seen[0] == ("segment", 0, 1) and seen[-1][0] == "parameterize"
    with pytest.raises(unfold_uv.Cancelled):
        unfold_uv.parametrize(v, f, progress=lambda s, d, t: False)
    dv, df = disk
    calls = []
    with pytest.raises(unfold_uv.Cancelled):
        unfold_uv.param(dv, df, method="arap", backend="cpu", tol=0, progress=lambda s, d, t: calls.append((s, d, t)) or d < 3)
    assert calls == [("solve", 1, 100), ("solve", 2, 100), ("solve", 3, 100)]


def test_an_exception_in_progress_propagates(disk):
    v, f = disk

    class Boom(Exception):
        pass

    def boom(stage, done, total):
        raise Boom(stage)

    with pytest.raises(Boom, match="segment"):
        unfold_uv.atlas(v, f, progress=boom)


def test_progress_sees_every_stage_in_order(mesh):
    v, f = mesh("gc_fox")
    seen = []
    unfold_uv.atlas(v, f, progress=lambda s, d, t: seen.append(s))
    stages = [s for i, s in enumerate(seen) if i == 0 or seen[i - 1] != s]
    assert stages[:4] == ["segment", "parameterize", "absorb", "pack"]
