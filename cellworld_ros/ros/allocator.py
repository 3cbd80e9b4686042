"""The C allocator's settings for a node that builds large messages over and over.

A 1 M-voxel cloud is 20 MB, and building and publishing one allocates a few buffers of that
size (the packed points, the serialized message, rclpy's copy of it). By default glibc gives
blocks that large their own mappings and returns them to the system when freed, so the next
cloud's buffers are fresh pages: on a virtual machine, faulting 20 MB in costs more than
filling it (a cloud took 25 to 45 ms instead of under 10). Keeping blocks up to 32 MB (glibc's
largest threshold) on the heap, and freed memory on it, makes the next cloud reuse the pages.
The price is resident memory that is not handed back: a few such buffers.
"""

from __future__ import annotations

import ctypes
import ctypes.util

#: glibc's mallopt parameter numbers (malloc.h).
M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
#: Blocks below this come from the heap (glibc allows at most 32 MB here).
MMAP_THRESHOLD_BYTES = 32 * 1024 * 1024
#: Free memory at the heap's top is returned to the system only beyond this.
TRIM_THRESHOLD_BYTES = 128 * 1024 * 1024


def keep_large_buffers() -> bool:
    """Apply the settings above; False where the C library is not glibc (nothing changes)."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)) and bool(
        mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES))
