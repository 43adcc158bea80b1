"""Many meshes at once with Ray Data (``pip install "ray[data]"``; imported only when called).

:func:`run` is ``unfold batch`` on a Ray cluster: one task per mesh (``ray.data.from_items``,
one block per path, then ``map``), each running ``unfold param`` or ``unfold atlas`` on its
file (:func:`unfold_uv.param_file`, :func:`unfold_uv.atlas_file`) and writing
``OUT_DIR/NAME`` and ``OUT_DIR/NAME.report.json``; a file that fails becomes a ``failed``
row with its error (errors are caught inside the task: an uncaught one would fail the whole
dataset). The rows, in input order, are written as ``OUT_DIR/summary.csv`` and
``OUT_DIR/summary.json`` with the columns of ``unfold batch``: file, status, error, faces,
seconds, energy, flips, output.

On one machine :func:`run` starts a local Ray if none is running. On a cluster, connect
first and give paths every node can read (a shared file system) and an ``out_dir`` every
node can write::

    import ray, unfold_uv.ray
    ray.init(address="auto")                    # on a node of the cluster (`ray start --head`)
    # or ray.init(address="ray://HEAD:10001")   # from outside, through Ray Client
    rows = unfold_uv.ray.run(paths, "/shared/out", mode="atlas", resolution=2048)

``unfold_uv`` must be installed on every node (``pip install ./python``, or a
``runtime_env``). Each task uses ``num_cpus`` of Ray's CPUs (default 1); unfold itself runs
its atlas on every core of its node, so fewer, larger tasks per node (``num_cpus`` = the
node's cores) avoid oversubscription on large meshes.
"""

from __future__ import annotations

import json
import os
import time
from typing import Any, Dict, List, Sequence, Union

from . import _unfold

PathLike = Union[str, "os.PathLike[str]"]

#: The columns of ``summary.csv``, as ``unfold batch`` writes them.
COLUMNS: List[str] = list(_unfold.BATCH_COLUMNS)


def output_for(input: PathLike, out_dir: PathLike) -> str:
    """The output of ``input`` in ``out_dir``, named as ``unfold batch`` names it (the same
    code): the file name with control characters, path separators and undecodable bytes as
    ``_``; an OFF input (no UVs) gets ``.obj`` appended."""
    return os.fspath(_unfold.batch_output_for(os.fspath(input), os.fspath(out_dir)))


def process(path: str, out_dir: str, mode: str, options: Dict[str, Any]) -> Dict[str, Any]:
    """One file: the row of the summary; never raises (an error is the row's ``error``)."""
    from . import atlas_file, param_file

    out = output_for(path, out_dir)
    report = out + ".report.json"
    row: Dict[str, Any] = {
        "file": path,
        "status": "failed",
        "error": None,
        "faces": None,
        "seconds": 0.0,
        "energy": None,
        "flips": None,
        "output": out,
    }
    t0 = time.perf_counter()
    try:
        if os.path.exists(report):
            os.unlink(report)
        run_file = param_file if mode == "param" else atlas_file
        run_file(path, out, report=report, **options)
        row["status"] = "ok"
        row["faces"], row["energy"], row["flips"] = _unfold.batch_report_fields(mode, report)
    except Exception as e:  # every failure is a row, as in `unfold batch`
        row["error"] = " ".join(str(e).split()) or type(e).__name__
    row["seconds"] = time.perf_counter() - t0
    return row


def _task(item: Dict[str, Any]) -> Dict[str, Any]:
    # One string column: Ray Data's blocks then agree on their schema whatever a row holds.
    row = process(item["path"], item["out_dir"], item["mode"], json.loads(item["options"]))
    return {"index": item["index"], "row": json.dumps(row)}


def write_summary(out_dir: str, mode: str, paths: Sequence[str], options: Dict[str, Any], rows: List[Dict[str, Any]]) -> None:
    """``summary.csv`` and ``summary.json`` as ``unfold batch`` writes them (the same code:
    fields quoted against formula injection, each file written atomically); the JSON lists
    the ``inputs`` and the keyword ``options``."""
    _unfold.batch_write_summary(out_dir, mode, list(paths), json.dumps(options), rows)


def run(
    paths: Sequence[PathLike],
    out_dir: PathLike,
    mode: str = "atlas",
    *,
    num_cpus: float = 1,
    **options: Any,
) -> List[Dict[str, Any]]:
    """Runs ``unfold param`` or ``unfold atlas`` (``mode``) on every file of ``paths`` with Ray
    Data, one task per file, and returns the summary rows in input order (dicts with the
    columns of :data:`COLUMNS`; ``status`` is ``"ok"`` or ``"failed"``). ``options`` are
    those of :func:`unfold_uv.param_file` or :func:`unfold_uv.atlas_file`. Writes
    ``out_dir/NAME``, ``out_dir/NAME.report.json``, ``out_dir/summary.csv`` and
    ``out_dir/summary.json``. Raises ``ValueError`` before any task starts for a bad mode, two
    inputs that would share an output, or an ``out_dir`` that holds an input."""
    import ray

    if mode not in ("param", "atlas"):
        raise ValueError(f"mode: expected 'param' or 'atlas', got {mode!r}")
    paths = [os.fspath(p) for p in paths]
    out_dir = os.path.abspath(os.fspath(out_dir))
    seen: Dict[str, str] = {}
    for p in paths:
        o = output_for(p, out_dir)
        if o in seen:
            raise ValueError(f"{seen[o]} and {p} would both be written to {o}")
        seen[o] = p
        if os.path.abspath(p) == o:
            raise ValueError(f"{p}: its output would overwrite it (out_dir is its folder)")
    os.makedirs(out_dir, exist_ok=True)
    if not paths:
        write_summary(out_dir, mode, paths, options, [])
        return []
    if not ray.is_initialized():
        ray.init()
    items = [
        {"index": i, "path": p, "out_dir": out_dir, "mode": mode, "options": json.dumps(options)}
        for i, p in enumerate(paths)
    ]
    ds = ray.data.from_items(items, override_num_blocks=len(items)).map(_task, num_cpus=num_cpus)
    done = sorted(ds.take_all(), key=lambda r: r["index"])
    rows = [json.loads(r["row"]) for r in done]
    write_summary(out_dir, mode, paths, options, rows)
    return rows


__all__ = ["run", "process", "output_for", "write_summary", "COLUMNS"]
