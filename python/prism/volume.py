"""Volumes: loading, numpy arrays, histograms, classification, rendering, isosurfaces and
isolines.

A numpy volume is indexed ``[z, y, x]`` (C order, x varying fastest), which is Prism's
sample order; ``dims``, ``spacing`` and ``origin`` are in (x, y, z) order. A C-contiguous
array of uint8, uint16, int16 or float32 is shared with the :class:`Volume`, not copied
(other numeric arrays are converted to float32 once). Do not write to an array while Prism
works on it.

:func:`marching_cubes` is scikit-image's ``measure.marching_cubes`` (same arguments, same
axis order, same four return values), computed by Prism; :func:`isosurface` is the same
extraction in Prism's world coordinates, as ``prism volume iso`` writes it.
"""

from __future__ import annotations

from typing import Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _prism
from ._prism import Volume

__all__ = ["Volume", "from_numpy", "isolines", "isosurface", "load", "marching_cubes", "render"]

VolumeLike = Union[Volume, np.ndarray]
Triple = Sequence[float]


def load(
    path,
    *,
    dims: Optional[Tuple[int, int, int]] = None,
    dtype: Optional[str] = None,
    endian: str = "little",
    spacing: Optional[Triple] = None,
    origin: Optional[Triple] = None,
    header_bytes: int = 0,
) -> Volume:
    """Load a volume file: ``.raw`` / ``.raw.gz`` (``dims=(X, Y, Z)``, ``dtype`` one of
    uint8, uint16, int16, float32, or both read from a name like
    ``engine_256x256x128_uint8.raw``), NRRD, MetaImage, NIfTI-1, VTK legacy structured
    points, a DICOM file or a folder of DICOM slices. The raw options are those of ``prism
    volume --dims --type --endian --spacing``; other formats carry them in their headers.
    Large raw files are memory-mapped, not read.
    """
    return _prism.load(path, dims, dtype, endian, spacing, origin, header_bytes)


def from_numpy(array: np.ndarray, spacing: Optional[Triple] = None, origin: Optional[Triple] = None) -> Volume:
    """A :class:`Volume` from a 3-D array indexed ``[z, y, x]``, with ``spacing`` and
    ``origin`` in (x, y, z) order (default 1 and 0). Shared without a copy when the array
    is C-contiguous uint8, uint16, int16 or float32."""
    return _prism.from_numpy(array, spacing, origin)


def isosurface(
    volume: VolumeLike, level: Optional[float] = None, *, normals: bool = True
) -> Tuple[np.ndarray, np.ndarray, Optional[np.ndarray]]:
    """The isosurface at ``level`` (default: the middle of the value range) as
    ``(vertices, faces, normals)``.

    ``vertices``: float32 (N, 3) world positions (x, y, z; spacing and origin applied);
    ``faces``: int32 (M, 3), counter-clockwise seen from the lower values, vertices shared
    (watertight inside the volume); ``normals``: float32 (N, 3) unit vectors towards lower
    values, or None with ``normals=False``. Topologically correct marching cubes (the
    asymptotic decider and interior tests), on every core.
    """
    return _prism.isosurface(volume, level, normals)


def marching_cubes(
    volume: np.ndarray,
    level: Optional[float] = None,
    *,
    spacing: Triple = (1.0, 1.0, 1.0),
    gradient_direction: str = "descent",
    step_size: int = 1,
    allow_degenerate: bool = True,
    method: str = "lewiner",
    mask: Optional[np.ndarray] = None,
) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Drop-in for ``skimage.measure.marching_cubes``: ``(verts, faces, normals, values)``
    in the array's axis order, scaled by ``spacing``, with ``values`` the volume
    interpolated at each vertex. ``method`` is accepted and ignored (Prism resolves
    ambiguous cubes topologically, as Lewiner's method does); ``step_size`` other than 1
    and ``mask`` raise ``ValueError``."""
    return _prism.marching_cubes(
        volume,
        level,
        spacing=tuple(float(s) for s in spacing),
        gradient_direction=gradient_direction,
        step_size=step_size,
        allow_degenerate=allow_degenerate,
        method=method,
        mask=mask,
    )


def isolines(field: np.ndarray, level: Union[float, Sequence[float]]) -> List:
    """Isolines of a 2-D array (indexed ``[y, x]``) by marching squares with the asymptotic
    decider: a list of float32 (M, 2) arrays of (x, y) points in grid units, one per
    connected line; a closed loop repeats its first point at its end. For a slice of a
    volume use ``vol.to_numpy()[z]``. With a sequence of levels, one such list per level."""
    return _prism.isolines(field, level)


def render(
    volume: VolumeLike,
    method: str = "raycast",
    *,
    mode: str = "composite",
    tf: Union[str, np.ndarray, None] = None,
    camera: Optional[Dict[str, object]] = None,
    size: Tuple[int, int] = (512, 512),
    step: Optional[float] = None,
    shade: Optional[bool] = None,
    iso_level: Optional[float] = None,
    background: Triple = (0.0, 0.0, 0.0),
) -> np.ndarray:
    """Direct volume rendering, as ``prism volume render``: returns premultiplied linear
    RGBA, float32 of shape (height, width, 4), row 0 at the top.

    * ``method``: ``raycast`` (default), ``shear-warp``, ``splat``, ``slices-axis``,
      ``slices-view``.
    * ``mode`` (raycast only): ``composite``, ``mip``, ``average``, ``iso`` (at
      ``iso_level``, default the middle of the value range).
    * ``tf``: ``"auto"`` (default: a step per material of the histogram), ``"ramp"``,
      ``"grey"``, ``"ct-bone"``, ``"ct-skin"``, a ``.toml``/``.json`` file, or an (N, 5)
      array of control points (value, r, g, b, opacity per voxel length).
    * ``camera``: a dict of ``azimuth``, ``elevation`` (degrees; default 0 and 20),
      ``distance`` (default: fit the volume), ``fov`` (30), ``target``, ``up`` (+z),
      ``orthographic``: VTK's ``ResetCamera()`` orbit.
    * ``size``: (width, height); ``step``: sample distance in voxel lengths (default 0.5);
      ``shade``: gradient shading of composite and iso (default on); ``background``: RGB.
    """
    return _prism.volume_render(volume, method, mode, tf, camera, tuple(size), step, shade, iso_level, tuple(background))
