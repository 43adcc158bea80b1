"""GPU ARAP: only where an adapter exists (UNFOLD_REQUIRE_GPU=1: a missing one fails)."""

import numpy as np

import unfold_uv


def test_compare_passes_on_a_disk(gpu, disk):
    v, f = disk
    r = unfold_uv.compare(v, f, iterations=10)
    assert r["adapter"] == gpu
    assert r["iterations"] == 10 and r["triangles"] == len(f)
    assert r["pass"], r
    assert len(r["energy_cpu"]) == len(r["energy_gpu"])


def test_param_on_the_gpu_is_near_the_cpu(gpu, disk):
    v, f = disk
    g = unfold_uv.param(v, f, "arap", backend="gpu", iterations=10, tol=0)
    c = unfold_uv.param(v, f, "arap", backend="cpu", iterations=10, tol=0)
    assert g.backend.startswith("gpu") and c.backend.startswith("cpu")
    diag = np.linalg.norm(np.ptp(c.uv, axis=0))
    assert np.abs(g.uv - c.uv).max() < 1e-3 * diag
    assert g.report["metrics"]["flipped"] == 0


def test_gpu_error_is_typed(disk):
    v, f = disk
    if unfold_uv.gpu_adapter() is not None:
        return
    try:
        unfold_uv.compare(v, f, iterations=1)
    except unfold_uv.GpuError as e:
        assert e.kind == "no_adapter"
