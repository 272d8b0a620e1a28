"""Ray queries against triangle meshes: closest hits and occlusion.

``Scene(vertices, faces, structure="bvh")`` builds one of the acceleration structures of
``prism bench accel`` over float (N, 3) ``vertices`` and int (M, 3) ``faces``. Its queries
take the arrays embreex and trimesh's ray module take -- float (R, 3) origins and
directions -- release the GIL and use every core::

    scene = prism.accel.Scene(mesh.vertices, mesh.faces)
    t, tri, uv = scene.intersect(origins, directions)
    blocked = scene.occluded(points, to_light, tmax=1.0)

``t`` is measured in units of each direction's length (``origin + t * direction``, as
Embree does); a hit counts for ``tmin <= t <= tmax``. Triangle ids are rows of ``faces``.

Structures: ``bvh`` (binary SAH BVH), ``bvh-wide`` (8-wide SIMD BVH, triangles packed in its
leaves: the fastest here), ``bvh-spatial`` (the same built with spatial splits, what the ray
tracers use), ``bvh-sphere``, ``grid``, ``octree``, ``kdtree`` and ``brute``.
"""

from __future__ import annotations

from typing import NamedTuple, Optional, Union

import numpy as np

from . import _prism

__all__ = ["Hits", "Scene", "STRUCTURES"]

STRUCTURES = ("bvh", "bvh-wide", "bvh-spatial", "bvh-sphere", "grid", "octree", "kdtree", "brute")

Bound = Union[float, np.ndarray, None]


class Hits(NamedTuple):
    """Closest hits, one row per ray."""

    t: np.ndarray
    """float32 (R,): distance in units of the direction's length; inf for a miss."""
    triangle: np.ndarray
    """int32 (R,): the hit triangle's row in ``faces``; -1 for a miss."""
    uv: np.ndarray
    """float32 (R, 2): barycentric weights of the triangle's second and third vertices."""


class Scene:
    """A triangle mesh with an acceleration structure, for ray queries."""

    def __init__(self, vertices, faces, structure: str = "bvh") -> None:
        self._scene = _prism.AccelScene(np.asarray(vertices), np.asarray(faces), structure)

    @property
    def structure(self) -> str:
        """The acceleration structure's name."""
        return self._scene.structure

    @property
    def triangle_count(self) -> int:
        return self._scene.triangle_count

    def intersect(self, origins, directions, tmin: Bound = 0.0, tmax: Bound = None) -> Hits:
        """Closest hit of each ray: ``Hits(t, triangle, uv)``.

        ``origins`` and ``directions`` are float32 or float64 arrays of shape (R, 3)
        (float32 C-contiguous arrays are read in place); ``tmin`` and ``tmax`` are numbers
        or float arrays of shape (R,) (default 0 and infinity).
        """
        t, tri, uv = self._scene.intersect(
            np.asarray(origins), np.asarray(directions), _bound(tmin), _bound(tmax)
        )
        return Hits(t, tri, uv)

    def occluded(self, origins, directions, tmin: Bound = 0.0, tmax: Bound = None) -> np.ndarray:
        """Whether each ray hits anything with ``tmin <= t <= tmax``: bool array (R,)."""
        return self._scene.occluded(np.asarray(origins), np.asarray(directions), _bound(tmin), _bound(tmax))

    # trimesh.ray's names, for code written against it.
    def intersects_first(self, ray_origins, ray_directions) -> np.ndarray:
        """The first triangle each ray hits, -1 for none (trimesh's ``intersects_first``)."""
        return self.intersect(ray_origins, ray_directions).triangle

    def intersects_any(self, ray_origins, ray_directions) -> np.ndarray:
        """Whether each ray hits anything (trimesh's ``intersects_any``)."""
        return self.occluded(ray_origins, ray_directions)

    def __repr__(self) -> str:
        return repr(self._scene)


def _bound(b: Bound) -> Optional[object]:
    if b is None:
        return None
    if np.isscalar(b):
        return float(b)
    return np.asarray(b)
