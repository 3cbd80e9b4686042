"""Build the node's messages from core state. Plain functions: state in, message out."""

from __future__ import annotations

import struct

import numpy as np
import yaml
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import ColorRGBA, Header, String
from visualization_msgs.msg import Marker, MarkerArray

from ..core import ElementTable, World, partition
from ..render import cloud

_POINT_FIELD_TYPES = {np.float32: PointField.FLOAT32, np.uint8: PointField.UINT8}


def parameter(name: str, value: str | bool | int) -> Parameter:
    """A string, bool or integer as an rcl_interfaces Parameter (an edit's outcome)."""
    if isinstance(value, str):
        v = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
    elif isinstance(value, bool):
        v = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=value)
    else:
        v = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=int(value))
    return Parameter(name=name, value=v)


def sim_time(step: int, step_period_s: float) -> Time:
    """Simulation time of a step: ``step * step_period_s``."""
    nanoseconds = int(round(step * step_period_s * 1e9))
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def clock(step: int, step_period_s: float) -> Clock:
    return Clock(clock=sim_time(step, step_period_s))


def point_cloud(world: World, table: ElementTable, frame_id: str, step_period_s: float,
                mode: str = "all") -> np.ndarray:
    """Every non-vacuum voxel (``surface``: every exposed one) as a serialized PointCloud2, in
    one uint8 buffer (publish it with :func:`serialized.publish`; ``bytes(...)`` for rclpy).

    Serialized here, not by rclpy: assigning 20 MB to ``PointCloud2.data`` and converting it
    costs about 30 ms. The message is serialized with a 4-byte placeholder for ``data``; the
    buffer is that message with the placeholder's room grown to the points, which are packed
    straight into it (a uint8 sequence needs no alignment; its start falls on 4 bytes anyway,
    after its uint32 length).
    """
    layout = cloud.point_layout(world.grid, mode)
    msg = PointCloud2()
    msg.header = Header(stamp=sim_time(world.step, step_period_s), frame_id=frame_id)
    msg.height, msg.width = 1, layout.count
    msg.fields = [PointField(name=name, offset=offset, datatype=_POINT_FIELD_TYPES[dtype], count=1)
                  for name, offset, dtype in cloud.FIELDS]
    msg.is_bigendian = False
    msg.point_step = cloud.POINT_STEP
    msg.row_step = cloud.POINT_STEP * layout.count
    msg.data = _DATA_PLACEHOLDER
    msg.is_dense = True
    template = serialize_message(msg)
    at = template.rindex(struct.pack("<I", len(_DATA_PLACEHOLDER)) + _DATA_PLACEHOLDER)
    head, tail = template[:at], template[at + 4 + len(_DATA_PLACEHOLDER):]
    points_at = len(head) + 4
    out = np.empty(points_at + layout.nbytes + len(tail), np.uint8)
    out[:len(head)] = np.frombuffer(head, np.uint8)
    out[len(head):points_at] = np.frombuffer(struct.pack("<I", layout.nbytes), np.uint8)
    cloud.write_points(world.grid, layout, world.origin, world.voxel_size, table.colors,
                       out[points_at:points_at + layout.nbytes])
    out[points_at + layout.nbytes:] = np.frombuffer(tail, np.uint8)
    return out


_DATA_PLACEHOLDER = b"\xc3\x11\x7e\x5a"


# A sentinel that cannot occur as a voxel centre: marks where a marker's points go.
_SENTINEL = 1.2345678901234567e300


def element_markers(centres: dict[int, np.ndarray], table: ElementTable, frame_id: str,
                    stamp: Time, voxel_size: float) -> bytes:
    """A serialized MarkerArray: one CUBE_LIST per element (DELETE where it has no voxels).

    rclpy builds a list of a million ``Point`` objects in about three seconds; instead the
    array is serialized with one sentinel point per marker, and each sentinel is replaced by
    the element's packed centres. A point is 24 bytes, so every later field keeps its CDR
    alignment.
    """
    markers, payloads = [], []
    for element in table.elements:
        if element.id == 0:
            continue
        points = centres.get(element.id, np.zeros((0, 3)))
        marker = Marker(header=Header(stamp=stamp, frame_id=frame_id), ns=element.name, id=0)
        if points.shape[0] == 0:
            marker.action = Marker.DELETE
        else:
            marker.type, marker.action = Marker.CUBE_LIST, Marker.ADD
            marker.pose.orientation.w = 1.0
            marker.scale.x = marker.scale.y = marker.scale.z = float(voxel_size)
            r, g, b = (c / 255.0 for c in element.color)
            marker.color = ColorRGBA(r=r, g=g, b=b, a=1.0)
            tag = _SENTINEL * (1 + element.id * 1e-6)
            marker.points = [Point(x=tag, y=tag, z=tag)]
            payloads.append((struct.pack("<ddd", tag, tag, tag), points))
        markers.append(marker)
    data = serialize_message(MarkerArray(markers=markers))
    return _splice_points(data, payloads)


def _splice_points(data: bytes, payloads) -> bytes:
    pieces, cursor = [], 0
    for sentinel, points in payloads:
        at = data.index(sentinel, cursor)
        # the sequence length is the uint32 before the point, or before 4 bytes of padding
        count_at = at - 4 if struct.unpack_from("<I", data, at - 4)[0] == 1 else at - 8
        pieces += [data[cursor:count_at], struct.pack("<I", points.shape[0]),
                   data[count_at + 4:at], np.ascontiguousarray(points, dtype="<f8").tobytes()]
        cursor = at + len(sentinel)
    pieces.append(data[cursor:])
    return b"".join(pieces)


def delete_all_markers(frame_id: str, stamp: Time) -> MarkerArray:
    return MarkerArray(markers=[Marker(header=Header(stamp=stamp, frame_id=frame_id),
                                       action=Marker.DELETEALL)])


def world_info(world: World, table: ElementTable, frame_id: str, step_period_s: float,
               scene_name: str, scene_text: str, extra: dict | None = None) -> String:
    """The YAML document of ``~/world_info``: everything a bag needs to be replayed."""
    document = {
        "world_size": list(world.shape),
        "voxel_size": world.voxel_size,
        "origin": list(world.origin),
        "frame_id": frame_id,
        "seed": world.seed,
        "step": world.step,
        "step_period_s": step_period_s,
        "scene": {"name": scene_name, "text": scene_text},
        "elements": table.to_dict()["elements"],
        "reactions": table.to_dict()["reactions"],
        "partition": partition.describe(),
        "points_fields": [name for name, _, _ in cloud.FIELDS],
    }
    document.update(extra or {})
    return String(data=yaml.safe_dump(document, sort_keys=False))


def world_diagnostics(stamp: Time, report: dict, table: ElementTable, rate_hz: float,
                      ms_per_step: float, paused: bool, fault: str = "",
                      published: dict[str, int] | None = None,
                      agents: dict[str, object] | None = None) -> DiagnosticArray:
    """``/diagnostics``: step, rate, voxels per element, the ledger, the hash, faults and the
    publish count of every topic. ERROR when the ledger is out of balance or a part faulted."""
    values = {"step": report["step"], "paused": paused, "step_rate_hz": f"{rate_hz:.2f}",
              "ms_per_step": f"{ms_per_step:.3f}", "ledger_balanced": report["balanced"],
              "state_hash": report["state_hash"]}
    for e in table.elements:
        if e.id:
            values[f"voxels.{e.name}"] = int(report["counts"][e.id])
    for name, row in report["ledger"].items():
        for term, count in row.items():
            values[f"ledger.{name}.{term}"] = count
    values.update(agents or {})  # the agents and what each carries
    for topic, count in (published or {}).items():
        values[f"published.{topic}"] = count
    problems = [] if report["balanced"] else ["LEDGER OUT OF BALANCE"]
    if fault:
        values["fault"] = fault
        problems.append(f"fault: {fault}")
    status = DiagnosticStatus(
        level=DiagnosticStatus.ERROR if problems else DiagnosticStatus.OK,
        name="cellworld: world", hardware_id="cellworld",
        message="; ".join(problems) or "ledger balanced",
        values=[KeyValue(key=str(k), value=str(v)) for k, v in values.items()])
    return DiagnosticArray(header=Header(stamp=stamp), status=[status])
