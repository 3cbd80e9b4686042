"""Requests as typed parameter lists (rcl_interfaces/srv/SetParametersAtomically).

Turns a request's ``Parameter`` messages into plain Python values, checking names and types,
and into core edit calls. Every problem raises :class:`RequestError` with a message that names
the parameter and what is allowed.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from rcl_interfaces.msg import Parameter, ParameterType

from ..core import edits

_T = ParameterType
_NUMBERS = (_T.PARAMETER_DOUBLE_ARRAY, _T.PARAMETER_INTEGER_ARRAY)
_TYPE_NAMES = {
    _T.PARAMETER_NOT_SET: "not set", _T.PARAMETER_BOOL: "bool", _T.PARAMETER_INTEGER: "integer",
    _T.PARAMETER_DOUBLE: "double", _T.PARAMETER_STRING: "string",
    _T.PARAMETER_BYTE_ARRAY: "byte[]", _T.PARAMETER_BOOL_ARRAY: "bool[]",
    _T.PARAMETER_INTEGER_ARRAY: "integer[]", _T.PARAMETER_DOUBLE_ARRAY: "double[]",
    _T.PARAMETER_STRING_ARRAY: "string[]",
}
_REGION_TYPES = {"box": _NUMBERS, "sphere": _NUMBERS, "points": _NUMBERS,
                 "cells": (_T.PARAMETER_INTEGER_ARRAY,)}
#: What each service takes: parameter name -> accepted types.
SCHEMAS = {
    "spawn": {**_REGION_TYPES, "element": (_T.PARAMETER_STRING,), "mode": (_T.PARAMETER_STRING,)},
    "remove": {**_REGION_TYPES, "element": (_T.PARAMETER_STRING,)},
    "step_simulation": {"steps": (_T.PARAMETER_INTEGER,)},
    "save_world": {"name": (_T.PARAMETER_STRING,)},
    "load_world": {"name": (_T.PARAMETER_STRING,)},
}
SNAPSHOT_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,127}$")
SNAPSHOT_SUFFIX = ".npz"


class RequestError(Exception):
    """A request the node refuses; nothing was changed."""


def _value(p: Parameter):
    v, t = p.value, p.value.type
    return {
        _T.PARAMETER_BOOL: lambda: v.bool_value, _T.PARAMETER_INTEGER: lambda: v.integer_value,
        _T.PARAMETER_DOUBLE: lambda: v.double_value, _T.PARAMETER_STRING: lambda: v.string_value,
        _T.PARAMETER_BYTE_ARRAY: lambda: list(v.byte_array_value),
        _T.PARAMETER_BOOL_ARRAY: lambda: list(v.bool_array_value),
        _T.PARAMETER_INTEGER_ARRAY: lambda: list(v.integer_array_value),
        _T.PARAMETER_DOUBLE_ARRAY: lambda: list(v.double_array_value),
        _T.PARAMETER_STRING_ARRAY: lambda: list(v.string_array_value),
    }.get(t, lambda: None)()


def parse(service: str, parameters: list[Parameter], schemas: dict | None = None) -> dict:
    """The request's parameters by name, checked against the service's schema (in
    ``schemas``, default SCHEMAS)."""
    schema = (SCHEMAS if schemas is None else schemas)[service]
    allowed = ", ".join(f"{n} ({'/'.join(_TYPE_NAMES[t] for t in ts)})" for n, ts in schema.items())
    values: dict = {}
    for p in parameters:
        if p.name not in schema:
            msg = f"unknown parameter {p.name!r} for {service}; allowed: {allowed}"
            raise RequestError(msg)
        if p.name in values:
            msg = f"parameter {p.name!r} given twice"
            raise RequestError(msg)
        if p.value.type not in schema[p.name]:
            expected = " or ".join(_TYPE_NAMES[t] for t in schema[p.name])
            got = _TYPE_NAMES.get(p.value.type, f"type {p.value.type}")
            msg = f"parameter {p.name!r} must be {expected}, got {got}"
            raise RequestError(msg)
        values[p.name] = _value(p)
    return values


def region(values: dict) -> edits.Region:
    """The one region of a spawn or remove request."""
    given = [k for k in edits.REGION_KINDS if k in values]
    if len(given) != 1:
        what = "no region" if not given else f"{len(given)} regions ({', '.join(given)})"
        msg = (f"{what}: give exactly one of box (double[6]: min xyz, max xyz), sphere "
               f"(double[4]: centre xyz, radius), cells (integer[]: i j k triples), points "
               f"(double[]: x y z triples)")
        raise RequestError(msg)
    kind = given[0]
    v = values[kind]
    if kind == "box":
        if len(v) != 6:
            msg = f"box needs 6 numbers (min x y z, max x y z), got {len(v)}"
            raise RequestError(msg)
        return edits.box(v[:3], v[3:])
    if kind == "sphere":
        if len(v) != 4:
            msg = f"sphere needs 4 numbers (centre x y z, radius), got {len(v)}"
            raise RequestError(msg)
        return edits.sphere(v[:3], v[3])
    return edits.cells(v) if kind == "cells" else edits.points(v)


def snapshot_name(service: str, parameters: list[Parameter]) -> str:
    """The ``name`` of a save or load request (required)."""
    values = parse(service, parameters)
    if "name" not in values:
        msg = f"{service} needs name (string): the snapshot's name"
        raise RequestError(msg)
    return values["name"]


def snapshot_file(name: str) -> str:
    """The file name of a snapshot; the name may not leave the worlds directory."""
    if not SNAPSHOT_NAME.match(name) or ".." in name:
        msg = (f"invalid snapshot name {name!r}: use 1 to 128 letters, digits, '_', '-' or '.', "
               f"not starting with '.', with no path separators and no '..'")
        raise RequestError(msg)
    return name if name.endswith(SNAPSHOT_SUFFIX) else name + SNAPSHOT_SUFFIX


@dataclass(frozen=True)
class Reply:
    successful: bool
    reason: str
