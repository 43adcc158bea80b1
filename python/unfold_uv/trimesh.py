"""trimesh integration (``pip install trimesh``; imported only when called).

:func:`unwrap` is ``trimesh.Trimesh.unwrap`` with unfold's atlas instead of xatlas: the same
result, a new mesh whose vertices are split by the atlas's vertex mapping, with the atlas's
faces and ``TextureVisuals`` holding the UVs.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    import trimesh as _trimesh


def unwrap(mesh: "_trimesh.Trimesh", image: Any = None, **options: Any) -> "_trimesh.Trimesh":
    """A copy of ``mesh`` with UV texture coordinates, as ``mesh.unwrap(image)`` returns it.

    Vertices are split where the atlas puts one vertex in several charts: the result's
    vertices are ``mesh.vertices[vmapping]``, its faces the atlas's (F, 3), its
    ``visual.uv`` the atlas's (M, 2) in ``[0, 1]``: :func:`unfold_uv.parametrize` at
    xatlas's defaults, as trimesh calls ``xatlas.parametrize``. ``options`` go to it
    (``chart_options``, ``pack_options``, ``progress``); ``image`` becomes the material's
    image.
    """
    import trimesh
    from trimesh.visual import TextureVisuals

    from . import parametrize

    vertices = np.asarray(mesh.vertices)
    vmap, faces, uv = parametrize(vertices, np.asarray(mesh.faces), **options)
    return trimesh.Trimesh(
        vertices=vertices[vmap],
        faces=faces,
        visual=TextureVisuals(uv=uv, image=image),
        process=False,
    )


__all__ = ["unwrap"]
