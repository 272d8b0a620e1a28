"""Prism from Python: Prism's renderers, volumes, isosurfaces and ray queries, with numpy
arrays in and out.

Areas (one module each):

* :mod:`prism.volume` -- volumes from files or numpy arrays, histograms, classification,
  direct volume rendering, isosurfaces (including a drop-in ``marching_cubes``) and isolines;
* :mod:`prism.accel` -- ray queries against triangle meshes (closest hit, occlusion);
* :func:`prism.load_scene`, :class:`prism.Scene` and :func:`prism.render` -- the ray tracers;
* :mod:`prism.radiosity` -- radiosity solutions as coloured meshes;
* :mod:`prism.mesh` and :mod:`prism.image` -- mesh and image files as arrays.

Errors: bad arguments raise ``ValueError``, file problems ``OSError`` (``FileNotFoundError``
for a missing file), each with Prism's one-line message. Long renders and solves stop on
Ctrl-C with ``KeyboardInterrupt``. Work runs with the GIL released, on every core.
"""

from __future__ import annotations

import os
from typing import Dict, Optional, Tuple, Union

import numpy as np

from . import _prism
from ._prism import Scene, __version__, builtin_scenes, data_file, thread_count
from . import accel, image, mesh, radiosity, volume

__all__ = [
    "Scene",
    "__version__",
    "accel",
    "builtin_scenes",
    "data_file",
    "image",
    "load_scene",
    "mesh",
    "radiosity",
    "render",
    "thread_count",
    "volume",
]


def load_scene(path_or_builtin: Union[str, "os.PathLike[str]"]) -> Scene:
    """Load a scene as ``prism render SCENE`` does.

    ``path_or_builtin`` is a scene file (``.toml``, pbrt-v4 ``.pbrt``, Mitsuba 3 ``.xml``),
    a mesh file (``.obj``, ``.ply``, ``.gltf``, ``.glb``: shown on a floor under a light) or
    the name of a built-in scene (see :func:`builtin_scenes`, e.g. ``"cornell"``). Files win
    over built-in names. What the loaders repaired is issued as :mod:`warnings`.
    """
    return _prism.load_scene(path_or_builtin)


def render(
    scene: Union[Scene, str],
    method: Optional[str] = None,
    *,
    spp: Optional[int] = None,
    width: Optional[int] = None,
    height: Optional[int] = None,
    seed: int = 0,
    max_depth: Optional[int] = None,
    sampler: Optional[str] = None,
    filter: Optional[str] = None,
    accel: str = "bvh",
    aux: bool = False,
) -> Union[np.ndarray, Tuple[np.ndarray, Dict[str, np.ndarray]]]:
    """Render ``scene`` (a :class:`Scene` or anything :func:`load_scene` takes).

    Returns the linear radiance image, float32 of shape (height, width, 3), row 0 at the
    top. With ``aux=True`` returns ``(image, buffers)`` where ``buffers`` holds the first-hit
    ``"albedo"`` (H, W, 3), world-space ``"normal"`` (H, W, 3) and ``"depth"`` (H, W,
    distance along the camera ray, 0 where nothing is hit), as ``prism render --aux``.

    The options are ``prism render``'s, with its defaults: ``method`` ``"raycast"``,
    ``"whitted"`` or ``"path"`` (default: the scene's own, e.g. path for ``cornell``),
    ``spp`` (default the scene's), ``width``/``height`` (default the scene's), ``seed``,
    ``max_depth``, ``sampler`` (``independent``, ``stratified``, ``halton``, ``sobol``),
    ``filter`` (``box``, ``tent``, ``gaussian``) and ``accel`` (``bvh``, ``brute``, ``grid``,
    ``octree``, ``kdtree``). The same scene, seed and settings give exactly the command
    line's image, at any thread count. Ctrl-C stops the render (``KeyboardInterrupt``).
    """
    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    return _prism.render(
        scene,
        method,
        spp,
        width,
        height,
        seed,
        max_depth,
        sampler,
        filter,
        accel,
        aux,
    )


