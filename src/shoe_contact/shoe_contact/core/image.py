"""Render a contact patch as an RGB image (pressure map | stick/slip map), toe at the top."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from shoe_contact.core.geometry import FloatArray

#: a small perceptual ramp (dark blue -> teal -> yellow), interpolated linearly
_RAMP = np.array(
    [[48, 18, 59], [70, 107, 227], [41, 187, 236], [49, 241, 140], [180, 241, 52], [250, 186, 57],
     [228, 70, 10]], dtype=float)
_STATE_RGB = np.array([[40, 40, 40], [46, 160, 67], [220, 50, 47]], dtype=np.uint8)


def colormap(values: FloatArray) -> NDArray[np.uint8]:
    """Map values in [0, 1] to RGB through the ramp."""
    v = np.clip(np.nan_to_num(values), 0.0, 1.0) * (len(_RAMP) - 1)
    lo = np.floor(v).astype(int)
    hi = np.minimum(lo + 1, len(_RAMP) - 1)
    w = (v - lo)[..., None]
    out: NDArray[np.uint8] = ((1 - w) * _RAMP[lo] + w * _RAMP[hi]).astype(np.uint8)
    return out


def render_patch(
    rows: int, cols: int, pressure: FloatArray, state: NDArray[np.uint8], scale: int = 8,
    gap: int = 4,
) -> NDArray[np.uint8]:
    """(H, W, 3) image: normal pressure (left) and CELL_* state (right), x (toe) upwards.

    Args:
        rows: grid size along x.
        cols: grid size along y.
        pressure: rows*cols normal pressure [Pa] (scaled to its maximum).
        state: rows*cols CELL_* values.
        scale: pixels per cell.
        gap: black columns between the panels.
    """
    if rows <= 0 or cols <= 0:
        return np.zeros((scale, 2 * scale + gap, 3), dtype=np.uint8)
    p = np.asarray(pressure, dtype=float).reshape(rows, cols)
    top = float(np.max(p)) if p.size else 0.0
    rgb_p = colormap(p / top if top > 0 else p)
    rgb_p[np.asarray(state).reshape(rows, cols) == 0] = _STATE_RGB[0]
    rgb_s = _STATE_RGB[np.clip(np.asarray(state).reshape(rows, cols), 0, 2)]
    # image rows go down: flip x so the toe is at the top; y (left) to the image's left
    panels = [np.flip(np.flip(img, axis=0), axis=1) for img in (rgb_p, rgb_s)]
    big = [np.repeat(np.repeat(img, scale, axis=0), scale, axis=1) for img in panels]
    sep = np.zeros((rows * scale, gap, 3), dtype=np.uint8)
    out: NDArray[np.uint8] = np.ascontiguousarray(np.concatenate([big[0], sep, big[1]], axis=1))
    return out
