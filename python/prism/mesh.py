"""Mesh files as numpy arrays: OBJ (with its materials' names), PLY (ASCII, binary,
``.ply.gz``) and glTF 2.0 (``.gltf``, ``.glb``) read; PLY, OBJ and glTF written.

Triangles keep the file's order and polygons become fans (v0, vk, vk+1), so triangle
indices match what other tools name triangles by.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import List, Optional

import numpy as np

from . import _prism

__all__ = ["Mesh", "load", "save"]


@dataclass
class Mesh:
    """A triangle mesh: ``vertices`` float32 (N, 3) and ``faces`` int32 (M, 3), with
    optional per-vertex ``normals`` (N, 3), ``uvs`` (N, 2), linear ``colors`` (N, 3) and
    per-triangle ``material_ids`` (M,) indexing ``materials``."""

    vertices: np.ndarray
    faces: np.ndarray
    normals: Optional[np.ndarray] = None
    uvs: Optional[np.ndarray] = None
    colors: Optional[np.ndarray] = None
    material_ids: Optional[np.ndarray] = None
    materials: List[str] = field(default_factory=list)
    warnings: List[str] = field(default_factory=list)


def load(path) -> Mesh:
    """Read a mesh file (chosen by extension). ``warnings`` lists what the reader repaired
    (non-finite normals recomputed, ...)."""
    return Mesh(**_prism.mesh_load(path))


def save(path, vertices, faces=None, *, normals=None, uvs=None, colors=None) -> None:
    """Write a mesh, chosen by extension: ``.ply`` (binary), ``.obj``, ``.gltf``, ``.glb``.

    ``vertices`` may also be a :class:`Mesh`, or any object with ``vertices`` and ``faces``
    attributes (a ``trimesh.Trimesh``), whose normals and colours are then written too
    unless given.
    """
    if faces is None and hasattr(vertices, "vertices") and hasattr(vertices, "faces"):
        m = vertices
        normals = normals if normals is not None else getattr(m, "normals", None)
        colors = colors if colors is not None else getattr(m, "colors", None)
        uvs = uvs if uvs is not None else getattr(m, "uvs", None)
        vertices, faces = m.vertices, m.faces
    if faces is None:
        raise ValueError("faces: expected an integer array of shape (M, 3), got None")
    arr = lambda a: None if a is None else np.asarray(a)  # noqa: E731
    _prism.mesh_save(path, np.asarray(vertices), np.asarray(faces), arr(normals), arr(uvs), arr(colors))
