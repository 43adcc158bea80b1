"""The exceptions of unfold_uv: one class per variant of the Rust ``unfold::Error``.

Every exception derives from :class:`Error`. Errors about the input's values (a mesh defect,
a bad argument or array, a limit) are also ``ValueError``; :class:`IoError` is also an
``OSError``; :class:`Timeout` is also a ``TimeoutError``.
"""

from __future__ import annotations

from typing import Optional

__all__ = [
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


class Error(Exception):
    """Base class of every unfold_uv error."""

    def __init__(self, message: str = "", **fields: object) -> None:
        super().__init__(message)
        self.message = message
        for k, v in fields.items():
            setattr(self, k, v)

    def __str__(self) -> str:
        return self.message


class MeshError(Error, ValueError):
    """The mesh has a defect the method cannot take (``unfold::MeshError``).

    Attributes: ``kind`` (snake_case name of the defect, e.g. ``"index_out_of_range"``,
    ``"non_manifold_edge"``, ``"closed"``), ``face`` and ``vertex`` (0-based input indices or
    None), ``line`` (1-based line of the input file or None), ``path`` (the file or None).
    """

    kind: Optional[str] = None
    face: Optional[int] = None
    vertex: Optional[int] = None
    line: Optional[int] = None
    path: Optional[str] = None


class ParseError(MeshError):
    """A mesh file could not be parsed (``Error::Parse``): ``path`` and ``line`` (None where the
    format has no lines, e.g. binary PLY, whose message starts with the byte offset)."""

    kind = "parse"


class InvalidArgument(Error, ValueError):
    """A bad option or argument (``Error::Invalid``), or an array of the wrong shape, dtype or
    values (the message names the array)."""


class LimitError(Error, ValueError):
    """An input over a resource limit, refused before anything was allocated
    (``Error::Limit``): ``what`` was counted, ``value`` against ``limit``; ``option`` is the CLI
    option that raises it (``--max-faces``; here the keyword ``max_faces=``, likewise
    ``max_file_bytes=`` and ``max_memory=``); ``path`` or None."""

    path: Optional[str] = None
    what: str = ""
    value: int = 0
    limit: int = 0
    option: str = ""


class IoError(Error, OSError):
    """Reading or writing a file failed (``Error::Io``): ``path``, ``errno`` (or None)."""

    def __init__(self, message: str = "", **fields: object) -> None:
        Error.__init__(self, message, **fields)
        self.filename = fields.get("path")
        self.strerror = message

    def __str__(self) -> str:
        return self.message


class ConfinedError(Error):
    """A file the input refers to lies outside the input's folder or is not a regular file
    (``Error::Confined``): ``path``, ``what`` (the referring place), ``reference``, ``reason``."""


class SolverError(Error):
    """A linear solve or factorisation failed (``Error::Solver``)."""


class GpuError(Error):
    """The GPU backend failed (``Error::Gpu``): ``kind`` is ``no_adapter``, ``device``,
    ``out_of_memory``, ``device_lost``, ``timeout`` or ``other``."""

    kind: str = "other"


class Cancelled(Error):
    """The run was cancelled: the ``progress`` callable returned False (``Error::Cancelled``).
    Ctrl-C raises ``KeyboardInterrupt`` instead, and an exception raised by ``progress``
    propagates as itself."""


class Timeout(Error, TimeoutError):
    """A run stopped at its deadline (``Error::Timeout``): ``seconds``."""

    seconds: float = 0.0
