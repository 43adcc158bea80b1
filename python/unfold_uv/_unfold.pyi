"""Type stubs of the compiled module ``unfold_uv._unfold`` (use the wrappers in ``unfold_uv``).

Arrays: vertices ``(N, 3)`` float32/float64, faces ``(F, 3)`` int32/int64/uint32/uint64,
uv ``(N, 2)`` float32/float64; outputs float64 and uint32. Functions returning ``str`` return
JSON text.
"""

from typing import Any, Callable, Dict, List, Optional, Tuple

import numpy as np
import numpy.typing as npt

_Progress = Optional[Callable[[str, int, int], Optional[bool]]]

GPU: bool
STRETCH_SHARE: float
MIN_FILL: float
DEFAULT_TOL: float
SCHEMA_VERSION: int

def check_mesh(
    vertices: npt.ArrayLike,
    faces: npt.ArrayLike,
    *,
    names: Tuple[str, str] = ("vertices", "faces"),
) -> Tuple[int, int]:
    """Checks a mesh's arrays; returns (vertices, faces) counts."""

def atlas(
    vertices: npt.ArrayLike,
    faces: npt.ArrayLike,
    *,
    method: str = "arap",
    resolution: Optional[int] = None,
    padding: int = 2,
    texels_per_unit: Optional[float] = None,
    max_stretch: Optional[float] = None,
    stretch_share: float = ...,
    min_fill: float = ...,
    max_angle: Optional[float] = None,
    iterations: int = 10,
    fast_pack: bool = False,
    hard_angle: Optional[float] = None,
    max_chart_area: Optional[float] = None,
    max_boundary_length: Optional[float] = None,
    max_faces: Optional[int] = None,
    max_memory: Optional[int] = None,
    progress: _Progress = None,
    report: bool = True,
    input: Optional[str] = None,
    output: Optional[str] = None,
    names: Tuple[str, str] = ("vertices", "faces"),
) -> Dict[str, Any]:
    """Keys: uv (M, 2) float64, xref (M,) uint32, indices (F, 3) uint32, chart (F,) uint32,
    charts, efficiency, width, height, pages, report (JSON text or None)."""

def param(
    vertices: npt.ArrayLike,
    faces: npt.ArrayLike,
    *,
    method: str = "arap",
    boundary: str = "circle",
    iterations: int = 100,
    tol: float = ...,
    init: str = "lscm",
    pins: Optional[Tuple[int, int]] = None,
    backend: str = "auto",
    preconditioner: str = "multigrid",
    cut: str = "none",
    injective: bool = False,
    orbifold: str = "442",
    cones: Optional[List[int]] = None,
    cone_placement: str = "far",
    orbifold_weights: str = "mean-value",
    max_cones: int = 8,
    area_distortion: float = 0.25,
    bff_boundary: str = "lengths",
    bff_extension: str = "harmonic",
    bff_shift: float = 0.0,
    corners: Optional[List[int]] = None,
    max_faces: Optional[int] = None,
    max_memory: Optional[int] = None,
    progress: _Progress = None,
    report: bool = True,
    input: Optional[str] = None,
    output: Optional[str] = None,
) -> Dict[str, Any]:
    """Keys: uv (M, 2) float64, xref (M,) uint32, uv_faces (F, 3) uint32, backend, fallback,
    report (JSON text or None)."""

def param_file(
    input: str,
    output: str,
    *,
    report: Optional[str] = None,
    method: str = "arap",
    boundary: str = "circle",
    iterations: int = 100,
    tol: float = ...,
    init: str = "lscm",
    pins: Optional[Tuple[int, int]] = None,
    backend: str = "auto",
    preconditioner: str = "multigrid",
    cut: str = "none",
    injective: bool = False,
    orbifold: str = "442",
    cones: Optional[List[int]] = None,
    cone_placement: str = "far",
    orbifold_weights: str = "mean-value",
    max_cones: int = 8,
    area_distortion: float = 0.25,
    bff_boundary: str = "lengths",
    bff_extension: str = "harmonic",
    bff_shift: float = 0.0,
    corners: Optional[List[int]] = None,
    uv_set: int = 0,
    allow_outside_paths: bool = False,
    max_faces: Optional[int] = None,
    max_file_bytes: Optional[int] = None,
    max_memory: Optional[int] = None,
) -> None: ...
def atlas_file(
    input: str,
    output: str,
    *,
    report: Optional[str] = None,
    method: str = "arap",
    resolution: Optional[int] = None,
    padding: int = 2,
    texels_per_unit: Optional[float] = None,
    max_stretch: Optional[float] = None,
    stretch_share: float = ...,
    min_fill: float = ...,
    max_angle: Optional[float] = None,
    iterations: int = 10,
    fast_pack: bool = False,
    hard_angle: Optional[float] = None,
    max_chart_area: Optional[float] = None,
    max_boundary_length: Optional[float] = None,
    uv_set: int = 0,
    allow_outside_paths: bool = False,
    max_faces: Optional[int] = None,
    max_file_bytes: Optional[int] = None,
    max_memory: Optional[int] = None,
) -> None: ...
def metrics(
    vertices: npt.ArrayLike,
    faces: npt.ArrayLike,
    uv: npt.ArrayLike,
    *,
    uv_faces: Optional[npt.ArrayLike] = None,
    atlas: bool = False,
    min_distance: float = 0.0,
) -> str: ...
def compare(
    vertices: npt.ArrayLike,
    faces: npt.ArrayLike,
    *,
    iterations: int = 100,
    cg_tol: float = 1e-6,
    preconditioner: str = "multigrid",
    subdivide: int = 0,
) -> str: ...
def gpu_adapter(allow_software: bool = True) -> str: ...
def demo_mesh() -> Tuple[Any, Any]:
    """The bundled demo mesh: vertices (N, 3) float64, faces (F, 3) uint32."""

def load(
    path: str,
    *,
    allow_outside_paths: bool = False,
    max_faces: Optional[int] = None,
    max_file_bytes: Optional[int] = None,
    max_memory: Optional[int] = None,
) -> Dict[str, Any]:
    """Keys: vertices (N, 3) float64, faces (T, 3) uint32, triangle_face (T,) uint32,
    polygons, format, path, uv (M, 2) float64 or None, uv_faces (T, 3) uint32 or None."""

def save(
    path: str,
    vertices: npt.ArrayLike,
    faces: npt.ArrayLike,
    uv: npt.ArrayLike,
    *,
    uv_faces: Optional[npt.ArrayLike] = None,
    uv_set: int = 0,
) -> None: ...
def methods() -> List[Dict[str, Any]]: ...
def system_limits() -> Dict[str, int]: ...

BATCH_COLUMNS: List[str]

def batch_output_for(input: str, out_dir: str) -> str: ...
def batch_report_fields(
    mode_name: str, report: str
) -> Tuple[Optional[int], Optional[float], Optional[int]]: ...
def batch_write_summary(
    out_dir: str,
    mode_name: str,
    inputs: List[str],
    options_json: str,
    rows: List[Dict[str, Any]],
) -> None: ...
