"""A depth image as colours, for people: near is bright and warm, far dark and blue."""

from __future__ import annotations

import numpy as np

#: Colour stops from near to far (r, g, b).
STOPS = np.array([[255, 244, 170], [250, 160, 60], [200, 60, 90], [90, 30, 130], [20, 20, 70]],
                 np.float64)
NOTHING = (0, 0, 0)  # +inf: no hit


def colour_depth(depth: np.ndarray) -> np.ndarray:
    """H x W x 3 uint8: finite depths spread over the stops, nearest to farthest; +inf black."""
    image = np.empty(depth.shape + (3,), np.uint8)
    image[...] = NOTHING
    finite = np.isfinite(depth)
    if not finite.any():
        return image
    near, far = float(depth[finite].min()), float(depth[finite].max())
    x = (depth[finite] - near) / max(far - near, 1e-9) * (len(STOPS) - 1)
    low = np.minimum(np.floor(x).astype(np.int64), len(STOPS) - 2)
    frac = (x - low)[:, None]
    image[finite] = np.round(STOPS[low] * (1 - frac) + STOPS[low + 1] * frac).astype(np.uint8)
    return image
