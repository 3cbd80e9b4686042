"""An isometric picture of voxels (numpy in, an RGB array out), and a minimal PNG writer.

Not a camera: no intrinsics, no depth. It draws each voxel as a small cube (bright top, two
darker sides) in painter's order, which is enough to show a world in a README or a log.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np

#: A cube's sprite is 2*S pixels wide and 2*S tall (its top face the upper S rows).
S = 4
TOP, LEFT, RIGHT = 1.0, 0.75, 0.55  # face brightness
BACKGROUND = (24, 26, 32)


def isometric(cells: np.ndarray, colors: np.ndarray, shape: tuple[int, int, int]) -> np.ndarray:
    """Draw voxels at integer ``cells`` (N x 3) with ``colors`` (N x 3 uint8); H x W x 3 uint8.

    The view looks down the (-1, -1, -1) diagonal: +x runs to the lower right, +y to the lower
    left, +z up. Cubes are painted from the farthest (small x + y + z) to the nearest.
    """
    nx, ny, nz = shape
    width = S * (nx + ny) + 2 * S
    height = S * (nx + ny) // 2 + S * nz + 2 * S
    image = np.empty((height, width, 3), np.uint8)
    image[...] = BACKGROUND
    if len(cells) == 0:
        return image
    i, j, k = (cells[:, a].astype(np.int64) for a in range(3))
    order = np.lexsort((k, i + j + k))
    i, j, k, rgb = i[order], j[order], k[order], colors[order].astype(np.float32)
    u = S * (i - j + ny - 1)
    v = S * (i + j) // 2 + S * (nz - 1 - k)
    faces = [np.clip(rgb * shade, 0, 255).astype(np.uint8) for shade in (TOP, LEFT, RIGHT)]
    for dy in range(2 * S):
        for dx in range(2 * S):
            face = 0 if dy < S else (1 if dx < S else 2)
            image[v + dy, u + dx] = faces[face]
    return image


def write_png(path, image: np.ndarray) -> None:
    """Write an H x W x 3 uint8 array as an 8-bit RGB PNG."""
    height, width, _ = image.shape
    raw = b"".join(b"\x00" + image[row].tobytes() for row in range(height))

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(
            ">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    with open(path, "wb") as handle:
        handle.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
                     + chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))
