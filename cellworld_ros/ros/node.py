"""The cellworld node: wires the world to topics, services and timers, and nothing else.

The work lives in :class:`WorldService` (the world and every change to it) and in
:mod:`messages` (state to message). Timers and services run on one single-threaded executor:
a service call is answered between two steps, never during one, and each step is one timer
tick, so no callback starves the others. Clouds and markers, the expensive views, are built
and published on a thread of their own from a copy of the grid taken under the world's lock,
so that stepping and services go on meanwhile (numba's OpenMP layer allows two parallel
kernels at once).
"""

from __future__ import annotations

import os
import sys
import time
from concurrent.futures import Future, ThreadPoolExecutor

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import (Parameter, ParameterEvent, ParameterType, ParameterValue,
                                SetParametersResult)
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String
from std_srvs.srv import SetBool, Trigger
from visualization_msgs.msg import MarkerArray

from ..core import CellworldError, Simulation, set_threads, threading_layer
from ..render.voxels import centres_by_element
from . import live_view, messages, parameters, requests
from .brush import Brush
from .parameters import ConfigError
from .paths import config_dir
from .world_service import EditOutcome, WorldService

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
EDITS_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
DIAGNOSTICS_PERIOD_S = 1.0
STATUS_PERIOD_S = 5.0
FASTDDS_PROFILE = "fastdds_large_messages.xml"


def _hz_period(rate_hz: float) -> float | None:
    return 1.0 / rate_hz if rate_hz > 0 else None


def _refusing(method):
    """A service method whose refused request (RequestError, a core error) gets
    ``successful: false`` and the error's message as its reason."""
    def wrapper(self, request, response):
        try:
            return method(self, request, response)
        except (requests.RequestError, CellworldError) as exc:
            return self._refuse(response, str(exc))
    wrapper.__name__ = method.__name__
    return wrapper


class CellworldNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__("cellworld", **kwargs)
        self.config = parameters.declare(self)
        set_threads(self.config.threads or os.cpu_count() or 1)
        self.world = WorldService(self.config)
        self._check_threading_layer()
        self.paused = self.config.start_paused
        self._published = {"points": -1, "markers": -1}
        self._markers_over_cap = False
        # clouds and markers are built and published on a thread of their own
        self._views = ThreadPoolExecutor(max_workers=1, thread_name_prefix="cellworld_views")
        self._view_jobs: dict[str, Future] = {}

        self.pub_info = self.create_publisher(String, "~/world_info", LATCHED)
        self.pub_points = self.create_publisher(PointCloud2, "~/points", LATCHED)
        self.pub_markers = self.create_publisher(MarkerArray, "~/markers", LATCHED)
        self.pub_edits = self.create_publisher(ParameterEvent, "~/edits", EDITS_QOS)
        self.pub_clock = self.create_publisher(Clock, "/clock", LATCHED)
        self.pub_diagnostics = self.create_publisher(DiagnosticArray, "/diagnostics", 10)

        edit = SetParametersAtomically
        self.create_service(edit, "~/spawn", self._callback(self._spawn))
        self.create_service(edit, "~/remove", self._callback(self._remove))
        self.create_service(Trigger, "~/clear", self._callback(self._clear))
        self.create_service(Trigger, "~/reset_simulation", self._callback(self._reset))
        self.create_service(SetBool, "~/set_paused", self._callback(self._set_paused))
        self.create_service(edit, "~/step_simulation", self._callback(self._step_simulation))
        self.create_service(edit, "~/save_world", self._callback(self._save))
        self.create_service(edit, "~/load_world", self._callback(self._load))
        self.create_service(Trigger, "~/list_worlds", self._callback(self._list))

        self._rate_timers: dict = {}
        self._restart_timers()
        self.create_timer(DIAGNOSTICS_PERIOD_S, self._callback(self._publish_diagnostics))
        self.create_timer(STATUS_PERIOD_S, self._callback(self._log_status))
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)

        self.brush = Brush(self, self.world.table, lambda: self.world.sim.world,
                           lambda: self.config, {"spawn": self._spawn, "remove": self._remove})
        self.live = live_view.serve(self, self.config, self.world)

        self._publish_world_info()
        self._publish_clock()
        self._publish_points(force=True)
        self._publish_markers(force=True)
        w = self.world.sim.world
        self.get_logger().info(
            f"scene {self.world.scene.name!r}: {list(w.shape)} cells of {w.voxel_size} m, "
            f"seed {w.seed}; stepping at {self.config.step_rate_hz} Hz"
            f"{' (paused)' if self.paused else ''}; data from {config_dir()}")

    # -- plumbing ----------------------------------------------------------------------------
    def _callback(self, fn):
        """Wrap a callback: quiet when the context is shutting down, never raising otherwise."""
        def wrapped(*args):
            try:
                return fn(*args)
            except Exception as exc:  # noqa: BLE001 - a callback must not take the node down
                if not self.context.ok():
                    return args[-1] if args else None
                self.get_logger().error(f"{fn.__name__} failed: {exc!r}")
                if args and (hasattr(args[-1], "success") or hasattr(args[-1], "result")):
                    return self._refuse(args[-1], f"internal error: {exc!r}")
                return args[-1] if args else None
        wrapped.__name__ = fn.__name__
        return wrapped

    def _check_threading_layer(self) -> None:
        """Step a tiny copy of the world once (this loads the JIT cache before the first real
        step), then check that numba runs on the thread-safe OpenMP layer."""
        probe = self.world.sim.world.copy()
        probe.grid = probe.grid[:4, :4, :4].copy()
        Simulation(probe, self.world.table).step(1)
        layer = threading_layer()
        if layer != "omp":
            self.get_logger().warning(f"numba threading layer is {layer!r}, expected 'omp': "
                                      f"two parallel kernels at once may abort the process")

    def _restart_timers(self) -> None:
        for timer in self._rate_timers.values():
            self.destroy_timer(timer)
        self._rate_timers = {}
        for name, rate, fn in (("step", self.config.step_rate_hz, self._step_tick),
                               ("points", self.config.points_rate_hz, self._publish_points),
                               ("markers", self.config.markers_rate_hz, self._publish_markers)):
            period = _hz_period(rate)
            if period:
                self._rate_timers[name] = self.create_timer(period, self._callback(fn))

    @staticmethod
    def _answer(response, successful: bool, reason: str):
        """Fill a SetParametersAtomically or a Trigger response."""
        if hasattr(response, "result"):
            response.result = SetParametersResult(successful=successful, reason=reason)
        else:
            response.success, response.message = successful, reason
        return response

    def _accept(self, response, reason: str):
        return self._answer(response, True, reason)

    def _refuse(self, response, reason: str):
        return self._answer(response, False, reason)

    def _stamp(self):
        return messages.sim_time(self.world.sim.world.step, self.config.step_period_s)

    # -- stepping and publishing -------------------------------------------------------------
    def _step_tick(self) -> None:
        if self.paused:
            return
        self.world.step(1)
        self._publish_clock()

    def _publish_clock(self) -> None:
        self.pub_clock.publish(messages.clock(self.world.sim.world.step, self.config.step_period_s))

    def _publish_world_info(self) -> None:
        with self.world.lock:
            msg = messages.world_info(self.world.sim.world, self.world.table, self.config.frame_id,
                                      self.config.step_period_s, self.world.scene.name,
                                      self.world.scene.text, self.world.snapshot_info)
        self.pub_info.publish(msg)

    def _unchanged(self, topic: str, force: bool) -> bool:
        """Whether a periodic publish can be skipped: nothing changed since the last one.

        Clouds are published even while nobody subscribes, so that the latched sample a late
        joiner receives is always the current world, never an old one."""
        return not force and self._published[topic] == self.world.version

    def _view_busy(self, topic: str) -> bool:
        """Whether the view thread is still building the previous ``topic`` (the next tick
        retries; nothing is queued behind it)."""
        running = self._view_jobs.get(topic)
        return running is not None and not running.done()

    def _in_background(self, topic: str, job, force: bool) -> None:
        """Run ``job`` (build and publish one view of the world) on the view thread, so that
        services are answered and steps taken meanwhile; ``force`` runs it here and now."""
        if force:
            job()
        else:
            self._view_jobs[topic] = self._views.submit(self._callback(job))

    def _publish_points(self, force: bool = False) -> None:
        if self._unchanged("points", force) or (not force and self._view_busy("points")):
            return
        with self.world.lock:  # a copy: the view thread builds while the world steps on
            self._published["points"] = self.world.version
            world = self.world.sim.world.copy()
        config, table = self.config, self.world.table

        def job() -> None:
            self.pub_points.publish(messages.point_cloud(
                world, table, config.frame_id, config.step_period_s, config.points_mode))
        self._in_background("points", job, force)

    def _publish_markers(self, force: bool = False) -> None:
        if self._unchanged("markers", force) or (not force and self._view_busy("markers")):
            return
        cap = self.config.markers_max_voxels
        with self.world.lock:
            self._published["markers"] = self.world.version
            total = int(self.world.sim.counts()[1:].sum())
            stamp = self._stamp()
            if cap == 0 or total > cap:
                if self._markers_over_cap:
                    return
                self._markers_over_cap = True
                if cap:
                    self.get_logger().warning(
                        f"{total} voxels exceed markers_max_voxels={cap}: markers deleted until "
                        f"the world is smaller (the full world is on ~/points)")
                self.pub_markers.publish(messages.delete_all_markers(self.config.frame_id, stamp))
                return
            self._markers_over_cap = False
            world = self.world.sim.world.copy()
        table, frame_id = self.world.table, self.config.frame_id

        def job() -> None:
            centres = centres_by_element(world.grid, world.origin, world.voxel_size,
                                         [e.id for e in table.elements if e.id])
            self.pub_markers.publish(messages.element_markers(centres, table, frame_id, stamp,
                                                              world.voxel_size))
        self._in_background("markers", job, force)

    def destroy_node(self) -> None:
        if self.live is not None:
            self.live.close()
        self._views.shutdown(wait=True, cancel_futures=True)
        super().destroy_node()

    def _publish_diagnostics(self) -> None:
        report = self.world.report()
        rate, ms = self.world.rates()
        values = {"step": report["step"], "paused": self.paused,
                  "step_rate_hz": f"{rate:.2f}", "ms_per_step": f"{ms:.3f}",
                  "ledger_balanced": report["balanced"], "state_hash": report["state_hash"]}
        for e in self.world.table.elements:
            if e.id:
                values[f"voxels.{e.name}"] = int(report["counts"][e.id])
        for name, row in report["ledger"].items():
            for term, count in row.items():
                values[f"ledger.{name}.{term}"] = count
        message = "ledger balanced" if report["balanced"] else "LEDGER OUT OF BALANCE"
        self.pub_diagnostics.publish(messages.diagnostics(
            messages.sim_time(report["step"], self.config.step_period_s), values,
            report["balanced"], message))

    def _log_status(self) -> None:
        rate, ms = self.world.rates()
        counts = self.world.sim.counts()
        self.get_logger().info(
            f"step {self.world.sim.world.step}: {rate:.1f} steps/s ({ms:.2f} ms/step), "
            f"{int(counts[1:].sum())} voxels; subscribers: points "
            f"{self.pub_points.get_subscription_count()}, markers "
            f"{self.pub_markers.get_subscription_count()}"
            f"{'; paused' if self.paused else ''}")

    # -- edits -------------------------------------------------------------------------------
    def _edit_reply(self, service: str, request_parameters, outcome: EditOutcome, response,
                    note: str = ""):
        r = outcome.result
        self.pub_edits.publish(ParameterEvent(
            stamp=self._stamp(), node=service, new_parameters=list(request_parameters),
            changed_parameters=[
                _parameter("step", outcome.step), _parameter("changed", r.changed),
                _parameter("skipped", r.skipped), _parameter("clipped", r.clipped),
                _parameter("state_hash", outcome.state_hash)]))
        return self._accept(response, f"{r.summary()} step={outcome.step} "
                                      f"state_hash={outcome.state_hash}{note}")

    @_refusing
    def _spawn(self, request, response):
        values = requests.parse("spawn", request.parameters)
        return self._edit_reply("spawn", request.parameters, self.world.spawn(values), response)

    @_refusing
    def _remove(self, request, response):
        values = requests.parse("remove", request.parameters)
        return self._edit_reply("remove", request.parameters, self.world.remove(values), response)

    def _clear(self, request, response):
        return self._edit_reply("clear", [], self.world.clear(), response)

    def _reset(self, request, response):
        outcome = self.world.reset()
        self._announce_new_world()
        return self._edit_reply("reset_simulation", [], outcome, response)

    def _announce_new_world(self) -> None:
        """After a reset or a load: the world's description and its step, at once."""
        self._publish_world_info()
        self._publish_clock()

    def _set_paused(self, request, response):
        self.paused = bool(request.data)
        response.success = True
        response.message = "paused" if self.paused else "stepping"
        return response

    @_refusing
    def _step_simulation(self, request, response):
        steps = requests.parse("step_simulation", request.parameters).get("steps", 1)
        limit = self.config.max_steps_per_call
        if not self.paused:
            raise requests.RequestError(
                "refused: the simulation is running; pause it first (~/set_paused true)")
        if not 1 <= steps <= limit:
            raise requests.RequestError(
                f"steps must be from 1 to max_steps_per_call={limit}, got {steps}")
        for _ in range(steps):
            self.world.step(1)
            self._publish_clock()
        return self._accept(response, f"stepped={steps} step={self.world.sim.world.step} "
                                      f"state_hash={self.world.sim.state_hash()}")

    @_refusing
    def _save(self, request, response):
        name = requests.snapshot_name("save_world", request.parameters)
        digest = self.world.save(name)
        return self._accept(response, f"saved {name!r} at step {self.world.sim.world.step} "
                                      f"state_hash={digest}")

    @_refusing
    def _load(self, request, response):
        name = requests.snapshot_name("load_world", request.parameters)
        outcome = self.world.load(name)
        self._announce_new_world()
        return self._edit_reply("load_world", request.parameters, outcome, response,
                                f" loaded {name!r}")

    def _list(self, request, response):
        names = self.world.list_snapshots()
        response.success, response.message = True, "\n".join(names)
        return response

    # -- parameters --------------------------------------------------------------------------
    def _validate_parameters(self, params) -> SetParametersResult:
        for p in params:
            if p.name == "points_mode" and p.value not in ("all", "surface"):
                return SetParametersResult(successful=False,
                                           reason="points_mode must be 'all' or 'surface'")
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params) -> None:
        values = {name: self.get_parameter(name).value for name in parameters.SPECS}
        self.config = parameters.config_from_values(values)
        self.world.max_edit_cells = self.config.max_edit_cells
        if any(p.name.endswith("_rate_hz") for p in params):
            self._restart_timers()
        if any(p.name in ("points_mode", "markers_max_voxels") for p in params):
            self._published = {"points": -1, "markers": -1}


def _parameter(name: str, value) -> Parameter:
    if isinstance(value, str):
        v = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
    else:
        v = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=int(value))
    return Parameter(name=name, value=v)


def main(args=None) -> int:
    # Large clouds need a bigger shared-memory segment than Fast DDS's default (512 KB).
    os.environ.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", str(config_dir() / FASTDDS_PROFILE))
    try:
        rclpy.init(args=args)
    except Exception as exc:  # noqa: BLE001 - e.g. a params file that does not parse
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else repr(exc)
        print(f"cellworld_node: cannot start: {first}", file=sys.stderr)
        return 2
    node, code = None, 0
    started = time.perf_counter()
    try:
        node = CellworldNode()
        node.get_logger().info(f"ready in {time.perf_counter() - started:.2f} s")
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin()
    except ConfigError as exc:
        print(f"cellworld_node: bad configuration: {exc}", file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        # a signal can shut the context down while the executor builds its wait set
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
