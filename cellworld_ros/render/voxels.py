"""Voxel centres grouped by element: what a CUBE_LIST marker per element needs."""

from __future__ import annotations

import numpy as np


def centres_by_element(grid: np.ndarray, origin, voxel_size: float,
                       element_ids) -> dict[int, np.ndarray]:
    """Per element id, the centres (N x 3, float64, metres) of its voxels, in grid order."""
    flat = grid.ravel()
    index = np.flatnonzero(flat)
    values = flat[index]
    order = np.argsort(values, kind="stable")
    index, values = index[order], values[order]
    out = {}
    for element_id in element_ids:
        lo, hi = np.searchsorted(values, [element_id, element_id + 1])
        cells = np.stack(np.unravel_index(index[lo:hi], grid.shape), axis=1)
        out[element_id] = np.asarray(origin, dtype=np.float64) + (cells + 0.5) * voxel_size
    return out
