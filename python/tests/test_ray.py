"""unfold_uv.ray.run on a local Ray cluster: a handful of shared meshes and a corrupt file."""

import csv
import json
import shutil

import pytest

ray = pytest.importorskip("ray")
import unfold_uv.ray as uray  # noqa: E402

NAMES = ["gc_cat_head", "gc_fox", "gp_slice", "c3d_suzanne"]


@pytest.fixture(scope="module")
def cluster():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    yield
    ray.shutdown()


def test_run_reports_the_corrupt_file_and_does_the_rest(cluster, shared, tmp_path):
    src = tmp_path / "in"
    src.mkdir()
    paths = []
    for n in NAMES:
        shutil.copy(shared / f"{n}.obj", src / f"{n}.obj")
        paths.append(str(src / f"{n}.obj"))
    bad = src / "corrupt.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 x\n")
    paths.insert(2, str(bad))
    out = tmp_path / "out"
    rows = uray.run(paths, out, mode="atlas", resolution=256)
    assert [r["file"] for r in rows] == paths
    by = {r["file"]: r for r in rows}
    assert by[str(bad)]["status"] == "failed" and "corrupt.obj:5" in by[str(bad)]["error"]
    for p in paths:
        if p == str(bad):
            continue
        r = by[p]
        assert r["status"] == "ok", r
        assert r["flips"] == 0 and r["faces"] > 0 and r["energy"] >= 0
        rep = json.load(open(r["output"] + ".report.json"))
        assert rep["page"]["width"] == 256 and rep["mesh"]["faces"] == r["faces"]
    with open(out / "summary.csv") as fh:
        table = list(csv.DictReader(fh))
    assert list(table[0]) == uray.COLUMNS
    assert [t["status"] for t in table] == [r["status"] for r in rows]
    s = json.load(open(out / "summary.json"))
    assert s["files"] == len(paths) and s["failed"] == 1
    assert s["inputs"] == paths and s["options"] == {"resolution": 256} and "input_dir" not in s
    assert [r["file"] for r in s["results"]] == paths


def test_param_mode_and_checks(cluster, shared, tmp_path):
    rows = uray.run([str(shared / "gc_fox.obj")], tmp_path, mode="param", method="lscm", cut="auto")
    assert rows[0]["status"] == "ok" and rows[0]["energy"] > 0
    with pytest.raises(ValueError, match="mode"):
        uray.run([], tmp_path, mode="render")
    with pytest.raises(ValueError, match="would both be written"):
        uray.run(["a/x.obj", "b/x.obj"], tmp_path)
    assert uray.output_for("d/a\nb.off", "o") == "o/a_b.off.obj"
