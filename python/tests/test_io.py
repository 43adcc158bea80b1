"""load and save through the crate's readers and writers."""

import numpy as np
import pytest

import unfold_uv

from conftest import REPO


@pytest.mark.parametrize("ext", ["obj", "ply", "glb", "gltf"])
def test_save_and_load_back(tmp_path, disk, ext):
    v, f = disk
    r = unfold_uv.param(v, f, "lscm")
    p = tmp_path / f"m.{ext}"
    unfold_uv.save(p, v, f, r.uv)
    m = unfold_uv.load(p)
    assert m.format == ("gltf" if ext == "glb" else ext)
    assert m.faces.shape == f.shape
    np.testing.assert_allclose(m.vertices[m.faces], v[f], atol=1e-6)
    tol = 1e-12 if ext in ("obj", "ply") else 1e-6  # glTF stores f32
    np.testing.assert_allclose(m.uv[m.uv_faces], r.uv[f], atol=tol)
    assert not [q for q in tmp_path.iterdir() if q.name.endswith(".tmp")]


def test_save_per_corner_uvs(tmp_path, mesh):
    v, f = mesh("gc_fox")
    a = unfold_uv.atlas(v, f, report=False)
    unfold_uv.save(tmp_path / "a.obj", v, f, a.uv, uv_faces=a.indices)
    m = unfold_uv.load(tmp_path / "a.obj")
    np.testing.assert_allclose(m.uv[m.uv_faces], a.uv[a.indices], atol=1e-12)


def test_save_checks(tmp_path, disk):
    v, f = disk
    with pytest.raises(unfold_uv.InvalidArgument, match="uv is required"):
        unfold_uv.save(tmp_path / "a.obj", v, f)
    with pytest.raises(unfold_uv.InvalidArgument, match="unsupported output file extension"):
        unfold_uv.save(tmp_path / "a.stl", v, f, np.zeros((len(v), 2)))
    with pytest.raises(unfold_uv.InvalidArgument, match="not glTF"):
        unfold_uv.save(tmp_path / "a.obj", v, f, np.zeros((len(v), 2)), uv_set=1)
    with pytest.raises(unfold_uv.IoError):
        unfold_uv.save(tmp_path / "no" / "a.obj", v, f, np.zeros((len(v), 2)))


def test_off_reads(tmp_path):
    p = tmp_path / "q.off"
    p.write_text("OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n")
    m = unfold_uv.load(p)
    assert m.format == "off" and m.uv is None
    assert m.faces.shape == (2, 3) and m.triangle_face.tolist() == [0, 0]


def test_load_without_uvs(shared):
    m = unfold_uv.load(shared / "gc_fox.obj")
    assert m.uv is None and m.uv_faces is None
    assert m.vertices.dtype == np.float64 and m.faces.dtype == np.uint32


def test_demo_mesh_is_the_bundled_file_and_unwraps_as_the_cli_demo():
    v, f = unfold_uv.demo_mesh()
    m = unfold_uv.load(REPO / "assets" / "bff_spothead.obj")
    np.testing.assert_array_equal(v, m.vertices)
    np.testing.assert_array_equal(f, m.faces)
    # The README's three lines: ARAP from LSCM, every triangle positive as written.
    r = unfold_uv.param(v, f, method="arap", backend="cpu")
    t = r.uv[f]
    area = (t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1]) - (t[:, 1, 1] - t[:, 0, 1]) * (
        t[:, 2, 0] - t[:, 0, 0]
    )
    assert (area > 0).all()
