"""Fixtures: the shared mesh corpus (``../shared/meshes`` beside the repository; a failure with
``UNFOLD_REQUIRE_SHARED=1``, else a skip), the CLI binary, the GPU adapter
(``UNFOLD_REQUIRE_GPU=1``: a missing adapter fails), and generated meshes."""

from __future__ import annotations

import os
import pathlib

import numpy as np
import pytest

import unfold_uv

REPO = pathlib.Path(__file__).resolve().parents[2]
SHARED = REPO.parent / "shared" / "meshes"


def _require(var: str) -> bool:
    return os.environ.get(var) == "1"


@pytest.fixture(scope="session")
def shared() -> pathlib.Path:
    if not SHARED.is_dir():
        if _require("UNFOLD_REQUIRE_SHARED"):
            pytest.fail(f"UNFOLD_REQUIRE_SHARED=1 but {SHARED} is missing")
        pytest.skip(f"{SHARED} is missing")
    return SHARED


@pytest.fixture(scope="session")
def mesh(shared):
    """``mesh(name)``: a shared mesh as (vertices, faces)."""
    cache = {}

    def get(name: str):
        if name not in cache:
            m = unfold_uv.load(shared / f"{name}.obj")
            cache[name] = (m.vertices, m.faces.astype(np.int64))
        return cache[name]

    return get


@pytest.fixture(scope="session")
def cli() -> pathlib.Path:
    """The `unfold` binary: ``UNFOLD_CLI``, else the newer of target/{debug,release}/unfold."""
    env = os.environ.get("UNFOLD_CLI")
    if env:
        return pathlib.Path(env)
    found = [p for p in (REPO / "target" / "debug" / "unfold", REPO / "target" / "release" / "unfold") if p.is_file()]
    if not found:
        pytest.skip("no unfold binary (cargo build first, or set UNFOLD_CLI)")
    return max(found, key=lambda p: p.stat().st_mtime)


@pytest.fixture(scope="session")
def gpu() -> str:
    name = unfold_uv.gpu_adapter(allow_software=True)
    if name is None:
        if _require("UNFOLD_REQUIRE_GPU"):
            pytest.fail("UNFOLD_REQUIRE_GPU=1 but no GPU adapter was found")
        pytest.skip("no GPU adapter")
    return name


def hex_disk(rings: int):
    """A flat disk of ``rings`` rings (ring k: 6k vertices at radius k / rings), lifted onto a
    paraboloid so it is curved; counter-clockwise faces."""
    pts = [(0.0, 0.0)]
    first = [0]
    for k in range(1, rings + 1):
        first.append(len(pts))
        m = 6 * k
        for j in range(m):
            a = 2 * np.pi * j / m
            pts.append((k / rings * np.cos(a), k / rings * np.sin(a)))
    faces = []
    for k in range(1, rings + 1):
        outer = [first[k] + j for j in range(6 * k)]
        no = len(outer)
        if k == 1:
            faces += [(0, outer[o], outer[(o + 1) % no]) for o in range(no)]
            continue
        inner = [first[k - 1] + j for j in range(6 * (k - 1))]
        ni, i, o = len(inner), 0, 0
        # One strip between the rings: step along whichever ring's next vertex comes first.
        while i < ni or o < no:
            if o < no and (i >= ni or (o + 1) / no <= (i + 1) / ni):
                faces.append((inner[i % ni], outer[o], outer[(o + 1) % no]))
                o += 1
            else:
                faces.append((inner[i], outer[o % no], inner[(i + 1) % ni]))
                i += 1
    p = np.array(pts)
    v = np.column_stack([p, 0.3 * (p**2).sum(1)])
    return v, np.array(faces, dtype=np.int64)


@pytest.fixture(scope="session")
def disk():
    return hex_disk(12)
