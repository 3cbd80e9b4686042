"""Serialized messages: what counts as one, and publishing one without copying it first.

rclpy's ``Publisher.publish(bytes)`` turns the bytes into a ``std::string`` (a copy of the
whole message) before rcl sees them; for a 20 MB cloud that copy costs milliseconds, and the
``bytes`` object itself is one more copy of a buffer built in numpy. rcl's own
``rcl_publish_serialized_message`` takes a pointer and a length, so a numpy buffer goes to the
middleware as it is: Fast DDS copies it into the writer's history (the one copy left) before the
call returns, and the buffer is free again. Called through ctypes on the rcl library rclpy has
already loaded; where that cannot be done, publishing falls back to rclpy's own path.
"""

from __future__ import annotations

import ctypes
import threading

import numpy as np

#: Types that hold a message already serialized (CDR with its encapsulation header).
SERIALIZED_TYPES = (bytes, bytearray, memoryview, np.ndarray)


def is_serialized(msg) -> bool:
    return isinstance(msg, SERIALIZED_TYPES)


def as_bytes(msg) -> bytes:
    """A serialized message as ``bytes`` (what rclpy's and foxglove's APIs take)."""
    return msg if isinstance(msg, bytes) else bytes(msg)


class _Allocator(ctypes.Structure):  # rcutils_allocator_t
    _fields_ = [("allocate", ctypes.c_void_p), ("deallocate", ctypes.c_void_p),
                ("reallocate", ctypes.c_void_p), ("zero_allocate", ctypes.c_void_p),
                ("state", ctypes.c_void_p)]


class _SerializedMessage(ctypes.Structure):  # rcl_serialized_message_t (rcutils_uint8_array_t)
    _fields_ = [("buffer", ctypes.c_void_p), ("buffer_length", ctypes.c_size_t),
                ("buffer_capacity", ctypes.c_size_t), ("allocator", _Allocator)]


_rcl_publish = None
_rcl_lock = threading.Lock()


def _rcl_publish_function():
    """``rcl_publish_serialized_message`` of the rcl library already in the process (rclpy
    loaded it; dlopen finds it by its soname), or None where it cannot be had."""
    global _rcl_publish
    with _rcl_lock:
        if _rcl_publish is None:
            try:
                function = ctypes.CDLL("librcl.so").rcl_publish_serialized_message
            except (OSError, AttributeError):
                function = False
            else:
                function.argtypes = [ctypes.c_void_p, ctypes.POINTER(_SerializedMessage),
                                     ctypes.c_void_p]
                function.restype = ctypes.c_int
            _rcl_publish = function
        return _rcl_publish or None


def publish(publisher, msg) -> None:
    """Publish a message object, or a serialized one (see :data:`SERIALIZED_TYPES`), on an
    rclpy publisher. A contiguous buffer is handed to rcl without a copy."""
    if not is_serialized(msg) or isinstance(msg, bytes):
        publisher.publish(msg)
        return
    view = np.frombuffer(msg, np.uint8) if not isinstance(msg, np.ndarray) else msg
    function = _rcl_publish_function()
    handle = publisher.handle
    if function is None or not view.flags.c_contiguous or not hasattr(handle, "pointer"):
        publisher.publish(as_bytes(view))
        return
    message = _SerializedMessage(view.ctypes.data, view.nbytes, view.nbytes)
    with handle:  # keeps the publisher alive for the call
        ret = function(handle.pointer, ctypes.byref(message), None)
    if ret != 0:
        _reset_rcl_error()
        msg = f"publishing on {publisher.topic_name} failed (rcl error {ret})"
        raise RuntimeError(msg)


def _reset_rcl_error() -> None:
    """Clear the error rcl left behind (rcl_reset_error is rcutils_reset_error)."""
    try:
        ctypes.CDLL("librcutils.so").rcutils_reset_error()
    except (OSError, AttributeError):
        pass
