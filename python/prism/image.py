"""Images as linear float32 arrays: PNG, JPEG, TGA, OpenEXR, Radiance ``.hdr`` and PFM
read; PNG (tone mapped, sRGB 8-bit), EXR, PFM and ``.hdr`` written."""

from __future__ import annotations

import numpy as np

from . import _prism

__all__ = ["read", "write"]


def read(path) -> np.ndarray:
    """Read an image as linear float32 (H, W, 3), row 0 at the top (PNG and JPEG are
    sRGB-decoded; alpha is dropped)."""
    return _prism.image_read(path)


def write(path, image, *, exposure: float = 0.0, tonemap: str = "clamp") -> None:
    """Write a linear (H, W, 3) or (H, W, 4) float array, by extension. ``exposure`` (stops)
    scales it first; ``tonemap`` (``clamp``, ``reinhard``, ``filmic``) applies to PNG."""
    _prism.image_write(path, np.asarray(image), exposure, tonemap)
