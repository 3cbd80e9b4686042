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
from rclpy._rclpy_pybind11 import RCLError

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
    rclpy publisher. A C-contiguous buffer other than ``bytes`` is handed to rcl without a copy;
    ``bytes`` and anything else go through rclpy's own ``publish`` (so does a subclass's
    override of it: none is used here). A failure raises rclpy's ``RCLError`` with rcl's
    message, as rclpy's own path does."""
    if not is_serialized(msg) or isinstance(msg, bytes):
        publisher.publish(msg)
        return
    function = _rcl_publish_function()
    handle = publisher.handle
    contiguous = msg.flags.c_contiguous if isinstance(msg, np.ndarray) else \
        memoryview(msg).c_contiguous
    if function is None or not contiguous or not hasattr(handle, "pointer"):
        publisher.publish(as_bytes(msg))
        return
    view = msg if isinstance(msg, np.ndarray) else np.frombuffer(msg, np.uint8)
    message = _SerializedMessage(view.ctypes.data, view.nbytes, view.nbytes)
    topic = publisher.topic_name
    with handle:  # keeps the publisher alive for the call
        ret = function(handle.pointer, ctypes.byref(message), None)
    if ret != 0:
        error = f"publishing on {topic} failed: {_take_rcl_error()} (rcl error {ret})"
        raise RCLError(error)


class _ErrorString(ctypes.Structure):  # rcutils_error_string_t
    _fields_ = [("str", ctypes.c_char * 1024)]  # RCUTILS_ERROR_MESSAGE_MAX_LENGTH


def _take_rcl_error() -> str:
    """The error rcl left behind (rcl_get_error_string, rcl_reset_error: rcutils' own), and
    clear it, as rclpy does after a failed call."""
    try:
        rcutils = ctypes.CDLL("librcutils.so")
        rcutils.rcutils_get_error_string.restype = _ErrorString
        text = rcutils.rcutils_get_error_string().str.decode(errors="replace")
        rcutils.rcutils_reset_error()
    except (OSError, AttributeError):
        return "no error string"
    return text
