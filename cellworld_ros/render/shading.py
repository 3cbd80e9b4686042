"""How a hit becomes a colour, shared by every renderer.

A renderer finds, per pixel, the element hit (0: nothing), the face's normal as a code
(+-1, +-2, +-3 for +-x, +-y, +-z; 0 where the camera sits inside matter and no face is hit)
and whether a shadow ray from the hit toward the light reaches open sky. The colour is the
element's colour times ``AMBIENT + (1 - AMBIENT) * max(0, n . LIGHT)`` where lit, ``AMBIENT``
where in shadow; the background where nothing is hit.
"""

from __future__ import annotations

import numpy as np
from numba import prange

from ..core.jit import jit_inline, jit_parallel

#: Direction toward the (infinitely far) light, world frame: high, from +x and a little +y.
LIGHT = np.array([0.5, 0.3, 0.8]) / np.linalg.norm([0.5, 0.3, 0.8])
AMBIENT = 0.35
BACKGROUND = np.array([24, 26, 32], np.uint8)
#: Shadow rays start this far (cells) off the face, so that they do not hit their own voxel.
SHADOW_OFFSET = 1e-4


def shade_table() -> np.ndarray:
    """Brightness by (normal code + 3, lit): a 7 x 2 float32 table."""
    table = np.full((7, 2), AMBIENT, np.float32)
    for code in (-3, -2, -1, 1, 2, 3):
        diffuse = max(0.0, float(np.sign(code) * LIGHT[abs(code) - 1]))
        table[code + 3, 1] = AMBIENT + (1.0 - AMBIENT) * diffuse
    return table


@jit_inline
def shade_pixel(rgb, v, u, label, normal, lit, colors, table, background) -> None:
    if label == 0:
        for c in range(3):
            rgb[v, u, c] = background[c]
        return
    b = table[normal + 3, 1 if lit else 0]
    for c in range(3):
        rgb[v, u, c] = np.uint8(min(255.0, colors[label, c] * b + 0.5))


@jit_parallel
def _shade_all(labels, normals, lit, colors, table, background, rgb) -> None:
    h, w = labels.shape
    for v in prange(h):
        for u in range(w):
            shade_pixel(rgb, v, u, labels[v, u], normals[v, u], lit[v, u], colors, table,
                        background)


def shade(labels: np.ndarray, normals: np.ndarray, lit: np.ndarray,
          colors: np.ndarray) -> np.ndarray:
    """The H x W x 3 rgb8 image of per-pixel labels, normal codes and lit flags."""
    rgb = np.empty(labels.shape + (3,), np.uint8)
    _shade_all(labels, normals.astype(np.int8), lit.astype(np.uint8),
               np.ascontiguousarray(colors, np.float32), shade_table(), BACKGROUND, rgb)
    return rgb
