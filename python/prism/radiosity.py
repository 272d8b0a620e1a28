"""Radiosity: solve a scene's diffuse interreflection (section 8 of the course notes) and get
the solved mesh, coloured by radiance, as arrays, with the energy bookkeeping as a dict."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Optional

import numpy as np

from . import _prism

__all__ = ["Solution", "solve"]


@dataclass
class Solution:
    """A radiosity solution as a mesh.

    ``vertices`` float32 (N, 3), ``faces`` int32 (M, 3), ``normals`` (N, 3), ``radiance``
    (N, 3) linear vertex radiance B / pi (Gouraud-interpolated, no T-vertex cracks),
    ``radiosity`` (N, 3) B in W/m^2, ``material_ids`` (M,), ``element`` (M,) the element
    each triangle belongs to, ``surface`` (M,) the input surface it lies on.

    ``energy``: ``emitted``, ``absorbed``, ``unshot``, ``lost`` (watts per RGB channel,
    ``emitted = absorbed + unshot + lost``), their luminance shares ``absorbed_share``,
    ``unshot_share``, ``lost_share`` and ``emitted_luminance``. ``stats``: elements,
    patches, form factors, timings, iterations, the sizes used.
    """

    vertices: np.ndarray
    faces: np.ndarray
    normals: Optional[np.ndarray]
    radiance: Optional[np.ndarray]
    radiosity: np.ndarray
    material_ids: Optional[np.ndarray]
    element: np.ndarray
    surface: np.ndarray
    energy: Dict[str, object]
    stats: Dict[str, object]


def solve(
    scene,
    method: str = "progressive",
    *,
    form_factor: str = "analytic",
    patch_size: Optional[float] = None,
    element_size: Optional[float] = None,
    fraction: float = 0.99,
    max_shots: int = 10000,
    tolerance: float = 1e-4,
    f_eps: float = 0.02,
    hemicube_res: int = 128,
    ff_samples: int = 4,
    ambient: bool = False,
    refine: int = 0,
    shadow_subdivision: bool = False,
) -> Solution:
    """Solve ``scene`` (a :class:`prism.Scene` or anything :func:`prism.load_scene` takes)
    by radiosity, with ``prism radiosity``'s options and defaults: ``method``
    ``matrix-jacobi``, ``matrix-gs``, ``progressive`` or ``hierarchical``; ``form_factor``
    ``analytic``, ``hemicube`` or ``raycast``; ``patch_size``/``element_size`` (default: an
    eighth of the largest surface side, and a quarter of that); ``fraction`` and
    ``max_shots`` (progressive); ``tolerance`` (matrix, hierarchical); ``f_eps``
    (hierarchical); ``refine`` rounds of adaptive subdivision; ``shadow_subdivision``.
    Ctrl-C stops the solver (``KeyboardInterrupt``)."""
    from . import Scene, load_scene

    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    d = _prism.radiosity_solve(
        scene,
        method,
        form_factor,
        patch_size,
        element_size,
        fraction,
        max_shots,
        tolerance,
        f_eps,
        hemicube_res,
        ff_samples,
        ambient,
        refine,
        shadow_subdivision,
    )
    return Solution(
        vertices=d["vertices"],
        faces=d["faces"],
        normals=d["normals"],
        radiance=d["radiance"],
        radiosity=d["radiosity"],
        material_ids=d["material_ids"],
        element=d["element"],
        surface=d["surface"],
        energy=d["energy"],
        stats=d["stats"],
    )


