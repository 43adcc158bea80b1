"""unfold_uv: UV parameterization and texture atlases of triangle meshes (the unfold crate).

Arrays in and out are numpy: vertices ``(N, 3)`` float32 or float64, faces ``(F, 3)`` int32 or
int64 (uint32 and uint64 are taken too), C or Fortran order. Every function checks its arrays
first and raises :class:`InvalidArgument` (a ``ValueError``) naming the array and the problem.
The work runs with the GIL released; functions that take ``progress=`` call
``progress(stage, done, total)`` as the library reports, and a return value of ``False`` cancels
(raising :class:`Cancelled`). Ctrl-C stops a run at the library's next report.

xatlas-python compatible: :func:`parametrize`, :class:`Atlas`, :class:`ChartOptions`,
:class:`PackOptions`, :func:`export`. unfold's own: :func:`atlas`, :func:`param`,
:func:`metrics`, :func:`compare`, :func:`load`, :func:`save`; ``unfold_uv.trimesh.unwrap`` and
``unfold_uv.ray.run`` (optional dependencies).
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import warnings
from dataclasses import dataclass
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np


def _runtime_dir() -> None:
    """Mesa's Vulkan loader complains on stderr when the GPU is probed without an
    ``XDG_RUNTIME_DIR`` (headless servers): a private one for this process, as the CLI makes,
    removed at exit."""
    if os.environ.get("XDG_RUNTIME_DIR"):
        return
    import atexit
    import shutil

    d = tempfile.mkdtemp(prefix="unfold-runtime-")
    os.chmod(d, 0o700)
    os.environ["XDG_RUNTIME_DIR"] = d
    atexit.register(shutil.rmtree, d, True)


_runtime_dir()

from . import _unfold  # noqa: E402
from ._errors import (
    Cancelled,
    ConfinedError,
    Error,
    GpuError,
    InvalidArgument,
    IoError,
    LimitError,
    MeshError,
    ParseError,
    SolverError,
    Timeout,
)

__all__ = [
    "parametrize",
    "Atlas",
    "ChartOptions",
    "PackOptions",
    "export",
    "atlas",
    "AtlasResult",
    "param",
    "ParamResult",
    "param_file",
    "atlas_file",
    "system_limits",
    "methods",
    "metrics",
    "compare",
    "gpu_adapter",
    "load",
    "demo_mesh",
    "LoadedMesh",
    "save",
    "Error",
    "MeshError",
    "ParseError",
    "InvalidArgument",
    "LimitError",
    "IoError",
    "ConfinedError",
    "SolverError",
    "GpuError",
    "Cancelled",
    "Timeout",
]

__version__ = "0.1.0"

Progress = Callable[[str, int, int], Optional[bool]]
PathLike = Union[str, "os.PathLike[str]"]


def _array(x: Any) -> Any:
    """`x` as given if it is an ndarray, else `np.asarray(x)` (lists, tuples, array-likes)."""
    return x if isinstance(x, np.ndarray) or x is None else np.asarray(x)


def _check_rows(name: str, a: Any, rows: int, cols: int) -> np.ndarray:
    """An optional per-vertex array (xatlas's normals and uvs): shape and finite values."""
    a = _array(a)
    if a.ndim != 2 or a.shape[1] != cols:
        raise InvalidArgument(f"{name}: expected shape (N, {cols}), got shape {a.shape}")
    if a.shape[0] != rows:
        raise InvalidArgument(
            f"{name}: expected {rows} rows (one per vertex of positions), got {a.shape[0]}"
        )
    if a.dtype.kind != "f":
        raise InvalidArgument(f"{name}: expected dtype float32 or float64, got {a.dtype}")
    bad = ~np.isfinite(a).all(axis=1)
    if bad.any():
        raise InvalidArgument(f"{name}: row {int(np.argmax(bad))} has a NaN or infinite value")
    return a


# --- xatlas-python compatible -----------------------------------------------------------------


class ChartOptions:
    """xatlas's ``ChartOptions``, attribute for attribute, with its defaults.

    unfold segments charts by a normal cone and splits them until every chart is a valid,
    little-stretched disk. Used: ``max_chart_area`` and ``max_boundary_length`` (0: no bound;
    larger charts are halved) and ``fix_winding`` (always on: every face is positive against
    its chart). xatlas's cost weights, ``max_cost``, ``max_iterations`` and
    ``use_input_mesh_uvs`` have no counterpart: set to other than their defaults, they raise
    a ``UserWarning`` and are ignored. (:func:`atlas` takes unfold's own chart options:
    ``max_angle``, ``max_stretch``, ``stretch_share``, ``min_fill``, ``hard_angle``,
    ``max_chart_area``, ``max_boundary_length``.)
    """

    __slots__ = (
        "fix_winding",
        "max_boundary_length",
        "max_chart_area",
        "max_cost",
        "max_iterations",
        "normal_deviation_weight",
        "normal_seam_weight",
        "roundness_weight",
        "straightness_weight",
        "texture_seam_weight",
        "use_input_mesh_uvs",
    )

    def __init__(self) -> None:
        self.fix_winding = False
        self.max_boundary_length = 0.0
        self.max_chart_area = 0.0
        self.max_cost = 2.0
        self.max_iterations = 1
        self.normal_deviation_weight = 2.0
        self.normal_seam_weight = 4.0
        self.roundness_weight = 0.01
        self.straightness_weight = 6.0
        self.texture_seam_weight = 0.5
        self.use_input_mesh_uvs = False

    def __repr__(self) -> str:
        return "ChartOptions(" + ", ".join(f"{k}={getattr(self, k)!r}" for k in self.__slots__) + ")"


class PackOptions:
    """xatlas's ``PackOptions``, attribute for attribute, with its defaults.

    Used: ``resolution`` (texels of the page's side; 0 with ``texels_per_unit`` 0: 1024),
    ``texels_per_unit`` (0: the densest that fits; with ``resolution`` 0 alone, the smallest
    page that holds every chart; with both, as many pages as it takes, page ``k`` holding the
    UVs with ``u`` in ``[k, k + 1]``), ``padding`` (texels between charts) and ``bilinear``
    (one more texel of padding). ``blockAlign``, ``bruteForce``, ``create_image``,
    ``max_chart_size``, ``rotate_charts`` and ``rotate_charts_to_axis`` are accepted and
    ignored (unfold's raster packer always tries rotations).
    """

    __slots__ = (
        "bilinear",
        "blockAlign",
        "bruteForce",
        "create_image",
        "max_chart_size",
        "padding",
        "resolution",
        "rotate_charts",
        "rotate_charts_to_axis",
        "texels_per_unit",
    )

    def __init__(self) -> None:
        self.bilinear = True
        self.blockAlign = False
        self.bruteForce = False
        self.create_image = False
        self.max_chart_size = 0
        self.padding = 0
        self.resolution = 0
        self.rotate_charts = True
        self.rotate_charts_to_axis = True
        self.texels_per_unit = 0.0

    def __repr__(self) -> str:
        return "PackOptions(" + ", ".join(f"{k}={getattr(self, k)!r}" for k in self.__slots__) + ")"


def _chart_args(chart_options: Any) -> Dict[str, Any]:
    """unfold's ``max_chart_area`` and ``max_boundary_length`` for xatlas chart options (an
    unfold_uv or an xatlas ``ChartOptions``); a ``UserWarning`` for each option without a
    counterpart that differs from xatlas's default."""
    if chart_options is None:
        return {}
    default = ChartOptions()
    ignored = [
        k
        for k in ChartOptions.__slots__
        if k not in ("max_chart_area", "max_boundary_length", "fix_winding")
        and hasattr(chart_options, k)
        # xatlas's own objects hold float32: its defaults compare equal to 1e-6.
        and not np.isclose(float(getattr(chart_options, k)), float(getattr(default, k)), rtol=1e-6, atol=0.0)
    ]
    if ignored:
        warnings.warn(
            "unfold_uv: chart_options " + ", ".join(ignored) + " have no counterpart in unfold and are ignored",
            UserWarning,
            stacklevel=3,
        )
    out: Dict[str, Any] = {}
    for k in ("max_chart_area", "max_boundary_length"):
        v = float(getattr(chart_options, k, 0.0))
        if not (v >= 0 and np.isfinite(v)):
            raise InvalidArgument(f"chart_options.{k} must be >= 0, got {v}")
        if v > 0:
            out[k] = v
    return out


def _pack_args(pack_options: Any) -> Dict[str, Any]:
    """unfold's ``resolution``, ``padding`` and ``texels_per_unit`` for xatlas pack options (an
    unfold_uv or an xatlas ``PackOptions``)."""
    po = pack_options if pack_options is not None else PackOptions()
    resolution = int(po.resolution)
    padding = int(po.padding)
    tpu = float(po.texels_per_unit)
    if resolution < 0:
        raise InvalidArgument(f"pack_options.resolution must be >= 0, got {resolution}")
    if padding < 0:
        raise InvalidArgument(f"pack_options.padding must be >= 0, got {padding}")
    if not (tpu >= 0 and np.isfinite(tpu)):
        raise InvalidArgument(f"pack_options.texels_per_unit must be >= 0, got {tpu}")
    return {
        # 0 and 0: about 1024 texels (unfold's default page); 0 with a density: the smallest page.
        "resolution": resolution if resolution > 0 else None,
        "texels_per_unit": tpu if tpu > 0 else None,
        "padding": padding + (1 if po.bilinear else 0),
    }


def _xatlas_uv(uv: np.ndarray, width: int, height: int) -> np.ndarray:
    """unfold's page ``[0, 1] x [0, h/w]`` as xatlas's ``(u / width, v / height)``, float32."""
    out = np.array(uv, dtype=np.float64)
    if height > 0 and width > 0:
        out[:, 1] *= width / height
    return out.astype(np.float32)


def _verbose(stage: str, done: int, total: int) -> None:
    print(f"unfold_uv: {stage} {done}/{total}", file=sys.stderr)


def parametrize(
    positions: Any,
    indices: Any,
    normals: Any = None,
    uvs: Any = None,
    *,
    chart_options: Optional[ChartOptions] = None,
    pack_options: Optional[PackOptions] = None,
    progress: Optional[Progress] = None,
) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A texture atlas of one mesh, as ``xatlas.parametrize``.

    Parameters
    ----------
    positions : (N, 3) float32 or float64
    indices : (F, 3) int32, int64 or uint32, indices into ``positions``
    normals : (N, 3) float, optional; checked, not used (unfold segments by face normals)
    uvs : (N, 2) float, optional; checked, not used
    chart_options, pack_options : :class:`ChartOptions`, :class:`PackOptions` (xatlas's own
        classes are taken too)
    progress : ``progress(stage, done, total) -> bool | None``; ``False`` cancels

    Returns
    -------
    vmapping : (M,) uint32, the input vertex of each output vertex
    indices : (F, 3) uint32, the output vertices of each input face, in the input's order
    uvs : (M, 2) float32 in ``[0, 1]`` (``u / width``, ``v / height`` of the page)
    """
    positions, indices = _array(positions), _array(indices)
    n, _ = _unfold.check_mesh(positions, indices, names=("positions", "indices"))
    if normals is not None:
        _check_rows("normals", normals, n, 3)
    if uvs is not None:
        _check_rows("uvs", uvs, n, 2)
    r = _unfold.atlas(
        positions,
        indices,
        progress=progress,
        report=False,
        names=("positions", "indices"),
        **_chart_args(chart_options),
        **_pack_args(pack_options),
    )
    return r["xref"], r["indices"], _xatlas_uv(r["uv"], r["width"], r["height"])


class Atlas:
    """Several meshes packed into one atlas, as ``xatlas.Atlas``.

    >>> a = Atlas(); a.add_mesh(v1, f1); a.add_mesh(v2, f2); a.generate()
    >>> vmapping, indices, uvs = a[1]
    """

    def __init__(self) -> None:
        self._meshes: List[Tuple[np.ndarray, np.ndarray]] = []
        self._result: Optional[List[Tuple[np.ndarray, np.ndarray, np.ndarray]]] = None
        self._charts = 0
        self._utilization = 0.0
        self._width = 0
        self._height = 0
        self._pages = 0

    def add_mesh(self, positions: Any, indices: Any, normals: Any = None, uvs: Any = None) -> None:
        """Adds a mesh: ``positions`` (N, 3) float, ``indices`` (F, 3) int; ``normals`` (N, 3)
        and ``uvs`` (N, 2) are checked, not used. The arrays are copied."""
        positions, indices = _array(positions), _array(indices)
        k = len(self._meshes)
        n, _ = _unfold.check_mesh(
            positions, indices, names=(f"positions (mesh {k})", f"indices (mesh {k})")
        )
        if normals is not None:
            _check_rows("normals", normals, n, 3)
        if uvs is not None:
            _check_rows("uvs", uvs, n, 2)
        self._meshes.append(
            (np.array(positions, dtype=np.float64), np.array(indices, dtype=np.int64))
        )
        self._result = None

    def generate(
        self,
        chart_options: Optional[ChartOptions] = None,
        pack_options: Optional[PackOptions] = None,
        verbose: bool = False,
        *,
        progress: Optional[Progress] = None,
    ) -> None:
        """Segments, flattens and packs every mesh added into one atlas (``progress`` as in
        :func:`parametrize`; ``verbose`` prints each report to stderr)."""
        if not self._meshes:
            raise InvalidArgument("Atlas.generate: no mesh added (add_mesh first)")
        chart_args = _chart_args(chart_options)
        offsets = np.cumsum([0] + [len(p) for p, _ in self._meshes])
        positions = np.concatenate([p for p, _ in self._meshes])
        indices = np.concatenate([f + o for (_, f), o in zip(self._meshes, offsets)])
        cb = progress
        if verbose:
            def cb(stage: str, done: int, total: int) -> Optional[bool]:
                _verbose(stage, done, total)
                return None if progress is None else progress(stage, done, total)
        r = _unfold.atlas(
            positions, indices, progress=cb, report=False, **chart_args, **_pack_args(pack_options)
        )
        uv = _xatlas_uv(r["uv"], r["width"], r["height"])
        xref, tris = r["xref"], r["indices"]
        out = []
        t0 = 0
        for (p, f), o in zip(self._meshes, offsets):
            t = tris[t0 : t0 + len(f)]
            t0 += len(f)
            used = np.unique(t)
            out.append(
                (
                    (xref[used] - o).astype(np.uint32),
                    np.searchsorted(used, t).astype(np.uint32),
                    uv[used],
                )
            )
        self._result = out
        self._charts = int(r["charts"])
        self._utilization = float(r["efficiency"])
        self._width, self._height, self._pages = int(r["width"]), int(r["height"]), int(r["pages"])

    def _generated(self) -> List[Tuple[np.ndarray, np.ndarray, np.ndarray]]:
        if self._result is None:
            raise InvalidArgument("Atlas: generate() has not run since the last add_mesh()")
        return self._result

    def get_mesh(self, mesh_index: int) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(vmapping (M,) uint32, indices (F, 3) uint32, uvs (M, 2) float32)`` of a mesh."""
        meshes = self._generated()
        if not 0 <= mesh_index < len(meshes):
            raise IndexError(
                f"Mesh index {mesh_index} out of bounds for atlas with {len(meshes)} meshes."
            )
        return meshes[mesh_index]

    def __getitem__(self, mesh_index: int) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.get_mesh(mesh_index)

    def __len__(self) -> int:
        return len(self._meshes)

    @property
    def mesh_count(self) -> int:
        return len(self._meshes)

    @property
    def chart_count(self) -> int:
        return self._charts

    @property
    def utilization(self) -> float:
        """Packing efficiency: summed UV area over the area of the UVs' bounding box."""
        return self._utilization

    @property
    def width(self) -> int:
        return self._width

    @property
    def height(self) -> int:
        return self._height

    @property
    def atlas_count(self) -> int:
        """Pages (1 unless ``texels_per_unit`` and ``resolution`` spill charts over)."""
        return self._pages


def export(
    path: PathLike,
    positions: Any,
    indices: Any = None,
    uvs: Any = None,
    normals: Any = None,
) -> None:
    """Writes an OBJ as ``xatlas.export``: ``v`` (and ``vn``, ``vt``) lines one per row of
    ``positions`` (N, 3), ``f`` lines from ``indices`` (F, 3) with the same index for every
    attribute. Written to a temporary file and renamed (atomic)."""
    positions = np.asarray(positions, dtype=np.float64)
    if positions.ndim != 2 or positions.shape[1] != 3:
        raise InvalidArgument(f"positions: expected shape (N, 3), got shape {positions.shape}")
    n = len(positions)
    if normals is not None:
        normals = _check_rows("normals", normals, n, 3)
    if uvs is not None:
        uvs = _check_rows("uvs", uvs, n, 2)
    if indices is not None:
        indices = np.asarray(indices)
        if indices.ndim != 2 or indices.shape[1] != 3 or indices.dtype.kind not in "iu":
            raise InvalidArgument(
                f"indices: expected an integer array of shape (F, 3), got {indices.dtype} {indices.shape}"
            )
        if len(indices) and (indices.min() < 0 or indices.max() >= n):
            raise InvalidArgument(f"indices: an index is out of range (positions has {n} rows)")
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "w") as w:
            np.savetxt(w, positions, fmt="v %.9g %.9g %.9g")
            if normals is not None:
                np.savetxt(w, normals, fmt="vn %.9g %.9g %.9g")
            if uvs is not None:
                np.savetxt(w, uvs, fmt="vt %.9g %.9g")
            if indices is not None:
                i = indices.astype(np.int64) + 1
                if uvs is not None and normals is not None:
                    cols = np.repeat(i, 3, axis=1)
                    np.savetxt(w, cols, fmt="f %d/%d/%d %d/%d/%d %d/%d/%d")
                elif uvs is not None:
                    np.savetxt(w, np.repeat(i, 2, axis=1), fmt="f %d/%d %d/%d %d/%d")
                elif normals is not None:
                    np.savetxt(w, np.repeat(i, 2, axis=1), fmt="f %d//%d %d//%d %d//%d")
                else:
                    np.savetxt(w, i, fmt="f %d %d %d")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


# --- unfold's own -----------------------------------------------------------------------------


@dataclass(frozen=True)
class AtlasResult:
    """The atlas of :func:`atlas`.

    uv : (M, 2) float64, one UV per chart corner, on the page ``[0, 1] x [0, height/width]``
        (``u`` in ``[k, k + 1]`` on page ``k``)
    xref : (M,) uint32, the input vertex of each UV vertex
    indices : (F, 3) uint32, the UV vertices of each input face, in the input's order
    chart : (F,) uint32, the chart of each input face
    charts : number of charts; width, height : the page in texels; pages : pages used
    efficiency : summed UV area over the area of the UVs' bounding box
    report : the JSON of ``unfold atlas --report`` as a dict (None with ``report=False``):
        charts, xref, timings, quality (flips, overlaps, stretch, ...)
    """

    uv: np.ndarray
    xref: np.ndarray
    indices: np.ndarray
    chart: np.ndarray
    charts: int
    efficiency: float
    width: int
    height: int
    pages: int
    report: Optional[Dict[str, Any]]


def atlas(
    vertices: Any,
    faces: Any,
    *,
    resolution: Optional[int] = None,
    padding: int = 2,
    texels_per_unit: Optional[float] = None,
    method: str = "arap",
    progress: Optional[Progress] = None,
    max_stretch: Optional[float] = None,
    stretch_share: float = _unfold.STRETCH_SHARE,
    min_fill: float = _unfold.MIN_FILL,
    max_angle: Optional[float] = None,
    iterations: int = 10,
    fast_pack: bool = False,
    hard_angle: Optional[float] = None,
    max_chart_area: Optional[float] = None,
    max_boundary_length: Optional[float] = None,
    report: bool = True,
    max_faces: Optional[int] = None,
    max_memory: Optional[int] = None,
) -> AtlasResult:
    """A texture atlas, as ``unfold atlas`` builds it (the same options, the same report).

    Parameters
    ----------
    vertices : (N, 3) float32 or float64
    faces : (F, 3) int32 or int64
    resolution : texels of the page's side (default 1024; with ``texels_per_unit`` alone the
        smallest page that holds every chart)
    padding : empty texels kept between charts and from the page's edge
    texels_per_unit : a fixed density (texels per mesh unit) instead of the densest that fits
    method : ``"arap"`` (ARAP from LSCM, or BFF on large disks) or ``"lscm"``
    progress : ``progress(stage, done, total) -> bool | None`` with stage ``"repair"``,
        ``"segment"``, ``"parameterize"`` (done = charts flattened), ``"absorb"``, ``"pack"``;
        returning ``False`` raises :class:`Cancelled`
    max_stretch, stretch_share, min_fill, max_angle (degrees), iterations, fast_pack,
    hard_angle (degrees), max_chart_area, max_boundary_length (mesh units): as ``unfold atlas
        --max-stretch ...`` (``stretch_share=inf`` and ``min_fill=0`` turn those splits off)
    report : also judge the atlas (flips, overlaps, stretch) into ``report``
    max_faces, max_memory : limits (default: from the machine's memory)
    """
    r = _unfold.atlas(
        _array(vertices),
        _array(faces),
        method=method,
        resolution=resolution,
        padding=padding,
        texels_per_unit=texels_per_unit,
        max_stretch=max_stretch,
        stretch_share=stretch_share,
        min_fill=min_fill,
        max_angle=max_angle,
        iterations=iterations,
        fast_pack=fast_pack,
        hard_angle=hard_angle,
        max_chart_area=max_chart_area,
        max_boundary_length=max_boundary_length,
        max_faces=max_faces,
        max_memory=max_memory,
        progress=progress,
        report=report,
    )
    return AtlasResult(
        uv=r["uv"],
        xref=r["xref"],
        indices=r["indices"],
        chart=r["chart"],
        charts=int(r["charts"]),
        efficiency=float(r["efficiency"]),
        width=int(r["width"]),
        height=int(r["height"]),
        pages=int(r["pages"]),
        report=json.loads(r["report"]) if r["report"] is not None else None,
    )


@dataclass(frozen=True)
class ParamResult:
    """The UV map of :func:`param`.

    uv : (M, 2) float64; without a cut one per input vertex (M = N; unreferenced vertices get
        (0, 0)), after ``cut="auto"`` one per UV vertex (seam vertices doubled)
    xref : (M,) uint32, the input vertex of each UV vertex (the identity without a cut)
    uv_faces : (F, 3) uint32, the UV vertices of each input face (``faces`` without a cut)
    backend : the backend that ran (``"cpu"`` or the GPU's name)
    fallback : why ``backend="auto"`` fell back to the CPU mid-run, or None
    report : the JSON of ``unfold param --report`` as a dict (None with ``report=False``)
    """

    uv: np.ndarray
    xref: np.ndarray
    uv_faces: np.ndarray
    backend: str
    fallback: Optional[str]
    report: Optional[Dict[str, Any]]


def param(
    vertices: Any,
    faces: Any,
    method: str = "arap",
    backend: str = "auto",
    iterations: int = 100,
    *,
    tol: float = _unfold.DEFAULT_TOL,
    boundary: str = "circle",
    init: str = "lscm",
    pins: Optional[Tuple[int, int]] = None,
    preconditioner: str = "multigrid",
    cut: str = "none",
    injective: bool = False,
    orbifold: str = "442",
    cones: Optional[Sequence[int]] = None,
    cone_placement: str = "far",
    orbifold_weights: str = "mean-value",
    max_cones: int = 8,
    area_distortion: float = 0.25,
    bff_boundary: str = "lengths",
    bff_extension: str = "harmonic",
    bff_shift: float = 0.0,
    corners: Optional[Sequence[int]] = None,
    progress: Optional[Progress] = None,
    report: bool = True,
    max_faces: Optional[int] = None,
    max_memory: Optional[int] = None,
) -> ParamResult:
    """A UV map, as ``unfold param`` computes it (the same options, the same report).

    Parameters
    ----------
    vertices : (N, 3) float32 or float64
    faces : (F, 3) int32 or int64; every component a disk unless ``cut="auto"``
    method : a name of :func:`methods` (``arap``, ``asap``, ``lscm``, ``scp``, ``bff``,
        ``abf``, ``linear-abf``, ``slim``, ``tutte-uniform``, ``tutte-cotan``, ``tutte-mvc``,
        ``tutte-floater``, ``tutte-relaxed``); a method that fails on a disk hands over to its
        nearest (the report's ``components[i].fallback`` says which and why)
    backend : ``"cpu"``, ``"gpu"`` or ``"auto"`` (where ARAP's iterations run)
    iterations, tol : ARAP's and SLIM's iteration limit and stopping rule
    boundary : ``"circle"`` or ``"square"`` (Tutte maps)
    init : ARAP's start: ``"lscm"`` or a Tutte method's name
    pins : LSCM pins ``(i, j)``: vertex i at (0, 0), j at (d, 0)
    preconditioner : the GPU CG's: ``"multigrid"`` or ``"jacobi"``
    cut : ``"none"`` or ``"auto"`` (cut closed, higher-genus and holed components to disks)
    injective : ARAP: where its map flips or overlaps its boundary, the bijective ARAP
        (a vanishing barrier over the chart and a scaffold) instead, as ``--injective on``
    orbifold, cones, cone_placement, orbifold_weights : ``method="orbifold"`` (closed genus-0
        meshes, cut through the cones, so ``uv_faces`` is per corner): ``"442"``, ``"333"``,
        ``"632"`` or ``"2222"``; cone vertex indices in cut-path order (default: placed
        ``"far"`` apart or at the largest ``"curvature"``); ``"mean-value"`` (bijective) or
        ``"cotan"`` weights. The report's ``components[i].orbifold`` has the cones, each
        seam's rotation and the seam mismatch. A closed genus-1 mesh gets a flat-torus map
    max_cones, area_distortion : ``method="bff"`` on a closed genus-0 mesh: cones placed
        greedily (at most ``max_cones``, without ``cones``) until the mean ``|ln σ1σ2|`` at the
        best scale is at most ``area_distortion``; the cut through them flattened by BFF
    bff_boundary, corners : ``method="bff"`` on a disk: ``"lengths"`` (kept, ``u = 0``),
        ``"circle"``, or ``"polygon"`` with ``corners`` (boundary vertex indices; equal turning
        angles, four corners give a rectangle)
    bff_extension : ``method="bff"`` on a disk: ``"harmonic"`` (both coordinates; the boundary
        exactly as built) or ``"conjugate"`` (``y`` the conjugate harmonic of ``x``, as the BFF
        program does)
    bff_shift : ``method="bff"`` on a disk: every Laplacian shifted by this times the identity
        (0; the BFF program's 1e-8 with ``bff_extension="conjugate"`` reproduces its maps)
    progress : ``progress("solve", iteration, max_iterations) -> bool | None`` after each
        iteration of ARAP or SLIM (direct methods do not report); ``False`` raises
        :class:`Cancelled`
    report : also compute the metrics into ``report``
    max_faces, max_memory : limits (default: from the machine's memory)
    """
    r = _unfold.param(
        _array(vertices),
        _array(faces),
        method=method,
        boundary=boundary,
        iterations=iterations,
        tol=tol,
        init=init,
        pins=None if pins is None else (int(pins[0]), int(pins[1])),
        backend=backend,
        preconditioner=preconditioner,
        cut=cut,
        injective=injective,
        orbifold=orbifold,
        cones=None if cones is None else [int(c) for c in cones],
        cone_placement=cone_placement,
        orbifold_weights=orbifold_weights,
        max_cones=max_cones,
        area_distortion=area_distortion,
        bff_boundary=bff_boundary,
        bff_extension=bff_extension,
        bff_shift=bff_shift,
        corners=None if corners is None else [int(c) for c in corners],
        max_faces=max_faces,
        max_memory=max_memory,
        progress=progress,
        report=report,
    )
    return ParamResult(
        uv=r["uv"],
        xref=r["xref"],
        uv_faces=r["uv_faces"],
        backend=r["backend"],
        fallback=r["fallback"],
        report=json.loads(r["report"]) if r["report"] is not None else None,
    )


def methods() -> List[Dict[str, Any]]:
    """Every method of :func:`param` in the CLI's order: ``name``, ``aliases``, ``label``,
    ``help``, ``reported_energy`` (what a batch summary's energy column reports: ``own``,
    ``conformal`` or ``arap``) and ``iterative``."""
    return list(_unfold.methods())


def metrics(
    vertices: Any,
    faces: Any,
    uv: Any,
    *,
    uv_faces: Any = None,
    atlas: bool = False,
    min_distance: float = 0.0,
) -> Dict[str, Any]:
    """Distortion and injectivity of a UV map, the JSON of ``unfold metrics --json`` as a dict
    (with ``atlas=True``: of ``unfold metrics --atlas``: charts, flips against each chart's
    orientation, exact overlaps, charts nearer than ``min_distance``, packing efficiency, ARAP
    energy at the best scale, L2 stretch).

    vertices (N, 3), faces (F, 3); uv (N, 2) per vertex, or (M, 2) with ``uv_faces`` (F, 3)
    indices into it per face corner.
    """
    return json.loads(
        _unfold.metrics(
            _array(vertices),
            _array(faces),
            _array(uv),
            uv_faces=_array(uv_faces),
            atlas=atlas,
            min_distance=min_distance,
        )
    )


def compare(
    vertices: Any,
    faces: Any,
    *,
    iterations: int = 100,
    cg_tol: float = 1e-6,
    preconditioner: str = "multigrid",
    subdivide: int = 0,
) -> Dict[str, Any]:
    """ARAP on the CPU and on the GPU from one start, the JSON of ``unfold compare --json`` as a
    dict (``pass``: within the tolerances). Needs a GPU adapter (software ones are taken);
    raises :class:`GpuError` without one. vertices (N, 3), faces (F, 3): one disk."""
    return json.loads(
        _unfold.compare(
            _array(vertices),
            _array(faces),
            iterations=iterations,
            cg_tol=cg_tol,
            preconditioner=preconditioner,
            subdivide=subdivide,
        )
    )


def gpu_adapter(allow_software: bool = True) -> Optional[str]:
    """The GPU adapter unfold would use (a software one only with ``allow_software``), or None."""
    try:
        return _unfold.gpu_adapter(allow_software)
    except GpuError:
        return None


@dataclass(frozen=True)
class LoadedMesh:
    """A mesh file read by :func:`load`.

    vertices : (N, 3) float64
    faces : (T, 3) uint32 triangles (polygons fan-triangulated, in file order)
    triangle_face : (T,) uint32, the file's face of each triangle
    uv : (M, 2) float64 or None, the file's UVs where every corner has one
    uv_faces : (T, 3) uint32 or None, the UV of each triangle corner
    format : ``"obj"``, ``"off"``, ``"ply"`` or ``"gltf"``; path : the file
    """

    vertices: np.ndarray
    faces: np.ndarray
    triangle_face: np.ndarray
    uv: Optional[np.ndarray]
    uv_faces: Optional[np.ndarray]
    format: str
    path: str


def demo_mesh() -> Tuple[np.ndarray, np.ndarray]:
    """The bundled demo mesh, the one ``cargo run --release`` (the CLI's demo) unwraps:
    Spot's head cut to a disk (Keenan Crane, public domain).

    Returns ``vertices`` (4537, 3) float64 and ``faces`` (9024, 3) uint32."""
    v, f = _unfold.demo_mesh()
    return v, f


def load(
    path: PathLike,
    *,
    allow_outside_paths: bool = False,
    max_faces: Optional[int] = None,
    max_file_bytes: Optional[int] = None,
    max_memory: Optional[int] = None,
) -> LoadedMesh:
    """Reads a mesh (``.obj``, ``.off``, ``.ply``, ``.gltf``, ``.glb``) with the crate's readers:
    files it names (glTF buffers, OBJ ``mtllib``) must lie in its folder unless
    ``allow_outside_paths``; sizes are checked against the limits before anything is
    allocated. Raises :class:`ParseError`, :class:`MeshError`, :class:`IoError`,
    :class:`ConfinedError` or :class:`LimitError`."""
    d = _unfold.load(
        os.fspath(path),
        allow_outside_paths=allow_outside_paths,
        max_faces=max_faces,
        max_file_bytes=max_file_bytes,
        max_memory=max_memory,
    )
    return LoadedMesh(
        vertices=d["vertices"],
        faces=d["faces"],
        triangle_face=d["triangle_face"],
        uv=d["uv"],
        uv_faces=d["uv_faces"],
        format=d["format"],
        path=d["path"],
    )


def save(
    path: PathLike,
    vertices: Any,
    faces: Any,
    uv: Any = None,
    *,
    uv_faces: Any = None,
    uv_set: int = 0,
) -> None:
    """Writes a mesh with UVs with the crate's writers, by extension: ``.obj`` (``v``, ``vt``,
    ``f v/vt``), ``.ply`` (binary, ``x y z s t``, seam vertices appended), ``.gltf``/``.glb``
    (a minimal glTF, the UVs as ``TEXCOORD_<uv_set>``). Atomic: written to a temporary file and
    renamed. vertices (N, 3), faces (F, 3); uv (N, 2) per vertex, or (M, 2) with ``uv_faces``
    (F, 3) per corner. The writers write UVs: ``uv`` is required."""
    if uv is None:
        raise InvalidArgument("save: uv is required (unfold's writers write a mesh with its UVs)")
    _unfold.save(
        os.fspath(path),
        _array(vertices),
        _array(faces),
        _array(uv),
        uv_faces=_array(uv_faces),
        uv_set=uv_set,
    )


def __getattr__(name: str) -> Any:
    """``unfold_uv.trimesh`` and ``unfold_uv.ray`` import on first use (their dependencies are
    optional)."""
    if name in ("trimesh", "ray"):
        import importlib

        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def system_limits() -> Dict[str, int]:
    """The machine's default limits: ``max_faces``, ``max_file_bytes``, ``max_memory``."""
    return dict(_unfold.system_limits())


def param_file(input: PathLike, output: PathLike, *, report: Optional[PathLike] = None, **options: Any) -> None:
    """``unfold param INPUT -o OUTPUT [--report REPORT]`` itself (``unfold::cli::run_param``):
    the input read with the crate's readers, the output written as the CLI writes it (an OBJ
    input streamed with ``vt`` added, polygons, groups and materials kept), atomically.
    ``options`` are :func:`param`'s (``method``, ``backend``, ``iterations``, ``tol``,
    ``boundary``, ``init``, ``pins``, ``preconditioner``, ``cut``) and ``uv_set``,
    ``allow_outside_paths``, ``max_faces``, ``max_file_bytes``, ``max_memory``."""
    _unfold.param_file(
        os.fspath(input),
        os.fspath(output),
        report=None if report is None else os.fspath(report),
        **options,
    )


def atlas_file(input: PathLike, output: PathLike, *, report: Optional[PathLike] = None, **options: Any) -> None:
    """``unfold atlas INPUT -o OUTPUT [--report REPORT]`` itself (``unfold::cli::atlas_cmd``).
    ``options`` are :func:`atlas`'s (``method``, ``resolution``, ``padding``,
    ``texels_per_unit``, ``max_stretch``, ``stretch_share``, ``min_fill``, ``max_angle``,
    ``iterations``, ``fast_pack``, ``hard_angle``, ``max_chart_area``, ``max_boundary_length``)
    and ``uv_set``, ``allow_outside_paths``,
    ``max_faces``, ``max_file_bytes``, ``max_memory``."""
    _unfold.atlas_file(
        os.fspath(input),
        os.fspath(output),
        report=None if report is None else os.fspath(report),
        **options,
    )
