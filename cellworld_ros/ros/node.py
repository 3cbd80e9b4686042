"""The cellworld node: wires the world to topics, services and timers, and nothing else.

The work lives elsewhere: :class:`ServedWorld` (the world and every change to it),
:mod:`messages` (state to message), :mod:`views` (the view thread, the marker cap),
:mod:`faults` (a fault stops only its part), :mod:`outputs` (publishers and their counts).
Timers and services run on one executor thread (rclpy's events executor, or its single-threaded
one: the ``executor`` parameter): a service call is answered between two steps, never during
one, and each step is one timer tick, so no callback starves the others.
Clouds and markers, the expensive views, are built and published on the view thread from a copy
of the grid taken under the world's lock, so that stepping and services go on meanwhile.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import ParameterEvent, SetParametersResult
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.qos_overriding_options import QoSOverridingOptions
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import CameraInfo, Image
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String
from std_srvs.srv import SetBool, Trigger
from visualization_msgs.msg import MarkerArray

from ..core import CellworldError, set_threads
from ..render.scene import VoxelScene
from ..render.cloud import MODES as POINTS_MODES
from ..render.voxels import centres_by_element
from . import live_view, messages, parameters, requests
from .agents import AgentPorts, spec_from_values
from .allocator import keep_large_buffers
from .brush import Brush
from .faults import STEPPING, Faults
from ..tools.precompile import CAMERA, CLOUD, STATE_HASH, kill_workers
from .kernel_loader import KernelLoader
from .middleware import use_node_profile
from .outputs import Outputs
from .cameras import messages as camera_messages
from .cameras.rig import CameraRig, output_key
from .cameras.settings import split_camera_parameter
from .parameters import ConfigError
from .paths import DataNotFoundError, config_dir
from .schedule import StepSchedule
from .served_world import EditOutcome, ServedWorld
from .views import MarkerCap, ViewThread, WorldCopy

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
EDITS_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
DIAGNOSTICS_PERIOD_S = 1.0
STATUS_PERIOD_S = 5.0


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
        threads = self.config.threads or os.cpu_count() or 1
        set_threads(threads)  # numba's count is per thread: the view thread sets its own
        self.served = ServedWorld(self.config)
        # the kernels' compile starts now, in worker processes; loaded once the world is out
        self._kernel = KernelLoader(self.served.state, self.served.table, self._kernel_loaded,
                                    self._kernels_loaded)
        self.paused = self.config.start_paused
        self.faults = Faults(self.get_logger().error)
        self.views = ViewThread(self.faults, alive=lambda: self.context.ok(), threads=threads)
        self._published = {"points": -1, "markers": -1}  # world version each view last showed
        self._marker_cap = MarkerCap()
        self._view_copy = WorldCopy()  # what view jobs build from, off the world's lock

        self.outputs = Outputs(self)
        self.outputs.add("world_info", String, "~/world_info", LATCHED)
        self.outputs.add("points", PointCloud2, "~/points", LATCHED)
        self.outputs.add("markers", MarkerArray, "~/markers", LATCHED)
        self.outputs.add("edits", ParameterEvent, "~/edits", EDITS_QOS)
        self.outputs.add("clock", Clock, "/clock", LATCHED)
        self.outputs.add("diagnostics", DiagnosticArray, "/diagnostics", 10)
        self.cameras = CameraRig.declare(self, self.served.state)
        self._camera_timers: dict = {}  # by rate
        self._wired_cameras: set[str] = set()
        for name in self.cameras.names:
            self._wire_camera(name)
        world = self.served.state
        self.served.add_start_agents([
            spec_from_values({"name": name, **values}, world.origin, world.voxel_size)
            for name, values in parameters.declare_agents(self).items()])
        self.agents = AgentPorts(self, self._service, moved=self._agent_moved)
        for name, camera in self.cameras.states.items():
            if camera.settings.mount and camera.settings.mount not in self.agents.agents:
                self.get_logger().warning(
                    f"camera {name!r} is mounted on {camera.settings.mount!r}, which is no "
                    f"agent: it stays where its parameters put it until that agent is spawned")

        edit = SetParametersAtomically
        self.create_service(edit, "~/spawn", self._service(self._spawn))
        self.create_service(edit, "~/remove", self._service(self._remove))
        self.create_service(Trigger, "~/clear", self._service(self._clear))
        self.create_service(Trigger, "~/reset_simulation", self._service(self._reset))
        self.create_service(SetBool, "~/set_paused", self._service(self._set_paused))
        self.create_service(edit, "~/step_simulation", self._service(self._step_simulation))
        self.create_service(edit, "~/save_world", self._service(self._save))
        self.create_service(edit, "~/load_world", self._service(self._load))
        self.create_service(Trigger, "~/list_worlds", self._service(self._list))

        # The step timer lives on a hidden node of its own, spun after this one: an executor
        # runs a node's ready timers before its ready services, and a node stepping flat out
        # always has its step timer ready, so a request that arrived during a step would
        # otherwise wait for the next step as well.
        self.stepper = Node(f"_{self.get_name()}_stepper", namespace=self.get_namespace(),
                            context=self.context, use_global_arguments=False,
                            enable_rosout=False, start_parameter_services=False)
        self._schedule = StepSchedule(self.config.step_rate_hz)
        self._status_logged = -STATUS_PERIOD_S  # when the status line was last logged
        self._rate_timers: dict = {}
        self._restart_timers()
        self.create_timer(DIAGNOSTICS_PERIOD_S, self._timer("diagnostics", self._publish_diagnostics))
        self.create_timer(STATUS_PERIOD_S, self._timer("status", self._log_status))
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)

        self.brush = Brush(self, self.served.table, lambda: self.served.state, lambda: self.config,
                           {"spawn": self._service(self._spawn),
                            "remove": self._service(self._remove)})
        self.live = live_view.serve(self, self.config, self.served, self.outputs,
                                    lambda job: self.views.run("voxel_grid", job))

        # the first world out needs the state hash and the cloud: the workers compile them
        # first (a few seconds), and the node loads them instead of compiling them beside them
        self._kernel.wait(STATE_HASH)
        self._kernel.wait(CLOUD)
        self._publish_world_info()
        self._publish_clock()
        self._publish_points(force=True)
        self._publish_markers(force=True)
        for name in self.cameras.names:
            self._publish_camera_pose(name)
        w = self.served.state
        self.get_logger().info(
            f"scene {self.served.scene.name!r}: {list(w.shape)} cells of {w.voxel_size} m, "
            f"seed {w.seed}; stepping at {self.config.step_rate_hz} Hz"
            f"{' (paused)' if self.paused else ''}; data from {config_dir()}")
        # Last: the world is out, and what the executor runs is compiled (the report of
        # /diagnostics: counts and state hash), before the kernels' compile holds numba's
        # lock for some seconds on a first start. Only ~/step_simulation waits for it.
        self.served.report()
        self._kernel.start()

    # -- plumbing ----------------------------------------------------------------------------
    def _timer(self, part: str, fn):
        """A timer (or subscription) callback: a fault stops ``part`` (stepping: pauses),
        reported once."""
        def tick(*args) -> None:
            if part in self.faults:
                return
            try:
                fn(*args)
            except Exception as exc:  # noqa: BLE001 - a fault stops its part, not the node
                if self.context.ok():
                    self._fault(part, exc)
        tick.__name__ = fn.__name__
        return tick

    def _fault(self, part: str, exc: Exception) -> None:
        """``part`` failed: report it once; a fault in stepping pauses the node."""
        if part == STEPPING:
            self.paused = True
        self.faults.report(part, exc)

    def _service(self, fn):
        """A service callback: an unexpected error refuses the request with its reason."""
        def handle(request, response):
            try:
                return fn(request, response)
            except Exception as exc:  # noqa: BLE001 - a request must get an answer
                if not self.context.ok():
                    return response
                self.get_logger().error(f"{fn.__name__} failed: {exc!r}")
                return self._refuse(response, f"internal error in {fn.__name__.lstrip('_')}: "
                                              f"{type(exc).__name__}: {exc}")
        handle.__name__ = fn.__name__
        return handle

    def _kernel_loaded(self, seconds: float, layer: str, error: Exception | None) -> None:
        """On the loader's thread: the step kernel is in, and stepping starts (or it failed
        to load: a stepping fault)."""
        if error is not None:
            self._fault(STEPPING, error)
            return
        self.get_logger().info(f"step kernel loaded in {seconds:.1f} s; stepping")
        if layer != "omp":
            self.get_logger().warning(f"numba threading layer is {layer!r}, expected 'omp': "
                                      f"two parallel kernels at once may abort the process")

    def compiling(self) -> bool:
        """Whether the kernel loader is still compiling."""
        return self._kernel.busy()

    def stop_compiling(self) -> None:
        """Kill the kernel loader's worker processes."""
        self._kernel.stop()

    def _kernels_loaded(self, seconds: float, failures: list[str]) -> None:
        """On the loader's thread: the other kernels (cloud, camera, ...) are in too."""
        self.get_logger().info(f"other kernels loaded in {seconds:.1f} s")
        for failure in failures:  # compiled again where used, which reports a real fault
            self.get_logger().warning(f"kernel not loaded ahead: {failure}")

    def _restart_timers(self) -> None:
        for name, timer in self._rate_timers.items():
            self._timer_owner(name).destroy_timer(timer)
        self._rate_timers = {}
        self._schedule.restart(self.config.step_rate_hz)
        for name, rate, fn in (("step", self.config.step_rate_hz, self._step_tick),
                               ("points", self.config.points_rate_hz, self._publish_points),
                               ("markers", self.config.markers_rate_hz, self._publish_markers)):
            period = _hz_period(rate)
            if period:
                part = STEPPING if name == "step" else name
                self._rate_timers[name] = self._timer_owner(name).create_timer(
                    period, self._timer(part, fn))

    def _timer_owner(self, name: str) -> Node:
        return self.stepper if name == "step" else self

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
        return messages.sim_time(self.served.state.step, self.config.step_period_s)

    def _resume_parts(self) -> None:
        """``set_paused false``, a reset or a load: every faulted part tries again."""
        self.faults.clear()
        self._published = {"points": -1, "markers": -1}
        self.cameras.forget_frames()

    # -- stepping and publishing -------------------------------------------------------------
    def _step_tick(self) -> None:
        if self.paused or not self._kernel.ready.is_set():
            self._schedule.restart()
            return
        for _ in range(self._schedule.steps_due(self.served.last_step_s())):
            self.agents.before_step()
            self.served.step(1)
            self._after_step()

    def _after_step(self) -> None:
        self.agents.after_step()
        self._publish_clock()

    def _publish_clock(self) -> None:
        self.outputs.publish("clock", messages.clock(self.served.state.step,
                                                     self.config.step_period_s))

    def _publish_world_info(self) -> None:
        with self.served.lock:
            msg = messages.world_info(self.served.state, self.served.table, self.config.frame_id,
                                      self.config.step_period_s, self.served.scene.name,
                                      self.served.scene.text, self.served.run_info)
        self.outputs.publish("world_info", msg)

    def _due(self, view: str, force: bool) -> bool:
        """Whether a periodic view should be rebuilt now: the world changed since it was last
        published, and the view is neither faulted nor still busy with the previous one.

        Clouds are published even while nobody subscribes, so that the latched sample a late
        joiner receives is always the current world, never an old one."""
        if force:
            return True
        return self._published[view] != self.served.version and self.views.may_run(view)

    def _in_background(self, view: str, job, force: bool) -> None:
        """Run ``job`` (build and publish one view of the world) on the view thread, so that
        services are answered and steps taken meanwhile; ``force`` runs it here and now."""
        self.views.run(view, job, here=force)

    def _publish_points(self, force: bool = False) -> None:
        if not self._due("points", force):
            return
        self._published["points"] = self.served.version
        config, table = self.config, self.served.table

        def job() -> None:
            world = self._view_copy.take(self.served)
            self.outputs.publish("points", messages.point_cloud(
                world, table, config.frame_id, config.step_period_s, config.points_mode))
        self._in_background("points", job, force)

    def _publish_markers(self, force: bool = False) -> None:
        if not self._due("markers", force):
            return
        cap = self.config.markers_max_voxels
        with self.served.lock:
            self._published["markers"] = self.served.version
            total = int(self.served.simulation.counts()[1:].sum())
            stamp = self._stamp()
            decision = self._marker_cap.decide(total, cap)
        if decision == "skip":
            return
        if decision == "delete":
            if cap:
                self.get_logger().warning(
                    f"{total} voxels exceed markers_max_voxels={cap}: markers deleted until "
                    f"the world is smaller (the full world is on ~/points)")
            self.outputs.publish("markers", messages.delete_all_markers(self.config.frame_id, stamp))
            return
        table, frame_id = self.served.table, self.config.frame_id

        def job() -> None:
            world = self._view_copy.take(self.served)
            centres = centres_by_element(world.grid, world.origin, world.voxel_size,
                                         [e.id for e in table.elements if e.id])
            self.outputs.publish("markers", messages.element_markers(
                centres, table, frame_id, messages.sim_time(world.step, self.config.step_period_s),
                world.voxel_size))
        self._in_background("markers", job, force)

    def destroy_node(self) -> None:
        if self.live is not None:
            self.live.close()
        self.views.shutdown()
        self.stepper.destroy_node()
        super().destroy_node()

    def _publish_diagnostics(self) -> None:
        report = self.served.report()
        rate, ms = self.served.rates()
        self.outputs.publish("diagnostics", messages.world_diagnostics(
            messages.sim_time(report["step"], self.config.step_period_s), report,
            self.served.table, rate, ms, self.paused, self.faults.summary(),
            self.outputs.counts(), self.agents.diagnostics()))

    def _log_status(self) -> None:
        # Ticks the executor could not run in time (its thread starved while a kernel compiled,
        # or held up before the first spin) all come at once: one line stands for them.
        now = time.monotonic()
        if now - self._status_logged < STATUS_PERIOD_S / 2:
            return
        self._status_logged = now
        rate, ms = self.served.rates()
        counts = self.served.simulation.counts()
        self.get_logger().info(
            f"step {self.served.state.step}: {rate:.1f} steps/s ({ms:.2f} ms/step), "
            f"{int(counts[1:].sum())} voxels; subscribers: points "
            f"{self.outputs.subscribers('points')}, markers {self.outputs.subscribers('markers')}"
            f"{'; paused' if self.paused else ''}")

    # -- edits -------------------------------------------------------------------------------
    def _edit_reply(self, service: str, request_parameters, outcome: EditOutcome, response,
                    note: str = ""):
        r = outcome.result
        self.outputs.publish("edits", ParameterEvent(
            stamp=self._stamp(), node=service, new_parameters=list(request_parameters),
            changed_parameters=[
                _parameter("seq", outcome.seq), _parameter("step", outcome.step),
                _parameter("changed", r.changed), _parameter("skipped", r.skipped),
                _parameter("clipped", r.clipped), _parameter("state_hash", outcome.state_hash)]))
        return self._accept(response, f"{r.summary()} step={outcome.step} "
                                      f"state_hash={outcome.state_hash}{note}")

    @_refusing
    def _spawn(self, request, response):
        values = requests.parse("spawn", request.parameters)
        return self._edit_reply("spawn", request.parameters, self.served.spawn(values), response)

    @_refusing
    def _remove(self, request, response):
        values = requests.parse("remove", request.parameters)
        return self._edit_reply("remove", request.parameters, self.served.remove(values),
                                response)

    @_refusing
    def _clear(self, request, response):
        return self._edit_reply("clear", [], self.served.clear(), response)

    @_refusing
    def _reset(self, request, response):
        outcome = self.served.reset()
        self._announce_new_world()
        return self._edit_reply("reset_simulation", [], outcome, response)

    def _announce_new_world(self) -> None:
        """After a reset or a load: faults cleared, the agents' topics and services to match,
        the world's description and its step."""
        self._resume_parts()
        self.agents.sync()
        self._publish_world_info()
        self._publish_clock()

    def _set_paused(self, request, response):
        self.paused = bool(request.data)
        if not self.paused:
            self._resume_parts()
        response.success = True
        response.message = "paused" if self.paused else "stepping"
        return response

    @_refusing
    def _step_simulation(self, request, response):
        steps = requests.parse("step_simulation", request.parameters).get("steps", 1)
        reason = self.served.step_paused(steps, self.paused, self.config.max_steps_per_call,
                                         after_each=self._after_step,
                                         before_each=self.agents.before_step)
        return self._accept(response, reason)

    @_refusing
    def _save(self, request, response):
        name = requests.snapshot_name("save_world", request.parameters)
        digest = self.served.save(name)
        return self._accept(response, f"saved {name!r} at step {self.served.state.step} "
                                      f"state_hash={digest}")

    @_refusing
    def _load(self, request, response):
        name = requests.snapshot_name("load_world", request.parameters)
        outcome = self.served.load(name)
        self._announce_new_world()
        return self._edit_reply("load_world", request.parameters, outcome, response,
                                f" loaded {name!r}")

    def _list(self, request, response):
        names = self.served.list_snapshots()
        response.success, response.message = True, "\n".join(names)
        return response

    # -- parameters --------------------------------------------------------------------------
    def _validate_parameters(self, params) -> SetParametersResult:
        refusal = self.cameras.refusal(params)
        if refusal:
            return SetParametersResult(successful=False, reason=refusal)
        for p in params:
            if p.name == "points_mode" and p.value not in POINTS_MODES:
                return SetParametersResult(
                    successful=False, reason=f"points_mode must be one of {', '.join(POINTS_MODES)}")
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params) -> None:
        values = {name: self.get_parameter(name).value for name in parameters.SPECS}
        self.config = parameters.config_from_values(values)
        self.served.max_edit_cells = self.config.max_edit_cells
        if any(p.name.endswith("_rate_hz") and not split_camera_parameter(p.name) for p in params):
            self._restart_timers()
        if any(p.name in ("points_mode", "markers_max_voxels") for p in params):
            self._published = {"points": -1, "markers": -1}
        for name, rate_changed in self.cameras.apply(params):
            if rate_changed:
                self._start_camera_timer(name)
            self._publish_camera_pose(name)

    # -- cameras -----------------------------------------------------------------------------
    def _wire_camera(self, name: str) -> None:
        base = f"~/camera/{name}"
        topics = [(key, Image, suffix) for key, suffix, _, _ in camera_messages.IMAGES]
        topics += [(key, CameraInfo, suffix) for key, suffix in camera_messages.INFOS]
        for key, msg_type, suffix in topics + [("pose", PoseStamped, "pose")]:
            # a profile of its own: rclpy writes the overridden policies into the one it gets
            qos = QoSProfile(depth=LATCHED.depth, reliability=LATCHED.reliability,
                             durability=LATCHED.durability)
            self.outputs.add(output_key(name, key), msg_type, f"{base}/{suffix}", qos,
                             qos_overriding_options=QoSOverridingOptions.with_default_policies())
        self.create_subscription(PoseStamped, f"{base}/set_pose", self._timer(
            f"camera.{name}", lambda msg: self._set_pose(name, msg)), 10)
        self._wired_cameras.add(name)
        self._start_camera_timer(name)

    def _start_camera_timer(self, name: str) -> None:
        """(Re)start the camera timers after camera ``name`` was added or its rate changed:
        one timer per rate, ticking its cameras together, so that the frames they ask for
        render in one batch from one copy of the world (with a timer each they tick at
        scattered times, and nearly every batch held one frame)."""
        for timer in self._camera_timers.values():
            self.destroy_timer(timer)
        by_rate: dict[float, list[str]] = {}
        for camera, state in self.cameras.states.items():
            if camera in self._wired_cameras:
                by_rate.setdefault(state.settings.rate_hz, []).append(camera)
        self._camera_timers = {rate: self.create_timer(
            1.0 / rate, lambda names=names: self._tick_cameras(names))
            for rate, names in by_rate.items()}

    def _tick_cameras(self, names: list[str]) -> None:
        """A tick of the cameras ``names`` (of one rate): each that is due asks for a frame,
        then one job renders them; an error in a camera's tick is that camera's fault."""
        start = False
        for name in names:
            try:
                start = self._render_camera(name) or start
            except Exception as exc:  # noqa: BLE001 - a fault stops its camera, not the node
                if self.context.ok():
                    self._fault(f"camera.{name}", exc)
        if start:
            self._start_frames_job()

    def _render_camera(self, name: str) -> bool:
        """Camera ``name``'s part of a tick: when due, ask for a frame (the view thread renders
        the frames asked for, in batches that share one copy of the world: CameraRig). True:
        no job is queued or running to render it, the caller starts one."""
        if f"camera.{name}" in self.faults or self.cameras.waiting(name):
            return False  # stopped by a fault, or one frame at a time
        if not self._kernel.loaded(CAMERA):
            return False  # its kernel compiles in a worker: a compile here would hold numba's lock
        watched = any(self.outputs.subscribers(output_key(name, key))
                      for key, _, _, _ in camera_messages.IMAGES)
        with self.served.lock:
            version = self.served.version
        if not self.cameras.due(name, version, watched):
            return False
        return self.cameras.ask(name, version, self.config.frame_id)

    def _start_frames_job(self) -> None:
        colors, period = self.served.table.colors, self.config.step_period_s

        def scene():  # on the view thread: the shared copy of the world, taken now
            w = self._view_copy.take(self.served)
            return (VoxelScene(w.grid, w.origin, w.voxel_size, colors, self._view_copy.version),
                    messages.sim_time(w.step, period))

        def failed(camera: str, exc: Exception) -> None:
            if self.context.ok():  # while shutting down a failed publish is no fault
                self.faults.report(f"camera.{camera}", exc)
        self._in_background("cameras", self.cameras.frames_job(
            scene, self.outputs.publish, failed), force=False)

    def _publish_camera_pose(self, name: str) -> None:
        self.outputs.publish(output_key(name, "pose"), self.cameras.pose_message(
            name, self.config.frame_id, self._stamp()))

    def _agent_moved(self, agent: str, state) -> None:
        """After a step (or a spawn): the cameras mounted on ``agent`` follow it."""
        world = self.served.state
        for name in self.cameras.follow(agent, state, world.voxel_size, world.origin):
            self._publish_camera_pose(name)

    def _set_pose(self, name: str, msg: PoseStamped) -> None:
        moved, warning = self.cameras.set_pose(name, msg, self.config.frame_id)
        if warning:
            self.get_logger().warning(warning)
        if moved:
            self._publish_camera_pose(name)


_parameter = messages.parameter


USAGE = """usage: cellworld_node [--ros-args [-p NAME:=VALUE]... [--params-file FILE] [-r OLD:=NEW]...]

The cellworld node: a falling-sand world served over ROS 2 (topics and services under
/cellworld/, /clock, /diagnostics). Parameters (defaults in config/cellworld.yaml):
"""


def _usage() -> str:
    lines = [f"  {name:<20} {spec.description}" for name, spec in parameters.SPECS.items()]
    return USAGE + "\n".join(lines)


#: Once the node is asked to stop (Ctrl-C, SIGTERM: rclpy's handler shuts the context down),
#: the most its own orderly shutdown may take before the process ends anyway.
STOP_DEADLINE_S = 1.0


def _exit_now(code: int) -> None:
    """End the process with ``code`` at once: compile workers killed, output flushed, no
    interpreter teardown."""
    kill_workers()  # a stop before the node's own shutdown got to them (a start's first parts)
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)


class _StopDeadline:
    """Ends the process STOP_DEADLINE_S after the context went down if main() has not ended
    it by then. A stop may come in the middle of a kernel's first compile (seconds, in numba's
    compiler lock): a view job or a callback that needs numba then waits for it, and so would
    the orderly shutdown that waits for them. Numba cannot abort a compile, so the process ends
    without it (``os._exit``); compiled kernels are written to the cache whole or not at all
    (numba writes a temporary file and renames it), so nothing half-done is left behind."""

    def __init__(self, context) -> None:
        self.code = 0  # main()'s exit code so far
        self._context = context
        threading.Thread(target=self._watch, name="cellworld_stop", daemon=True).start()

    def _watch(self) -> None:
        # the context goes down in rclpy's own signal thread, without Python: polling sees it
        # whatever the main thread is waiting for
        while self._up():
            time.sleep(0.05)
        time.sleep(STOP_DEADLINE_S)
        _exit_now(self.code)

    def _up(self) -> bool:
        try:
            return self._context.ok()
        except Exception:  # noqa: BLE001 - a context torn down under us is down
            return False


def _second_interrupt_stops_at_once(*_) -> None:
    """The first Ctrl-C: rclpy shuts down. A second one (a shutdown that hangs) raises
    KeyboardInterrupt, as Python's default does."""
    signal.signal(signal.SIGINT, signal.default_int_handler)


class _NodesInOrder(SingleThreadedExecutor):
    """A single-threaded executor that serves its nodes in the order they were added (rclpy
    keeps them in a set, in no order): the node's services before its stepper's timer."""

    def __init__(self) -> None:
        super().__init__()
        self._order: list[Node] = []

    def add_node(self, node: Node) -> bool:
        if node not in self._order:
            self._order.append(node)
        return super().add_node(node)

    def get_nodes(self) -> list[Node]:
        added = set(super().get_nodes())
        return [n for n in self._order if n in added]


def _spin(node: CellworldNode) -> None:
    """Spin the node and its stepper until shutdown on the executor its ``executor``
    parameter names. The events executor is the default: rclpy's single-threaded one rebuilds
    its wait set in Python on every wake, which on a node stepping flat out costs as much as a
    step (the island steps about half as fast on it: docs/performance.md)."""
    if node.config.executor == "events":
        from rclpy.experimental import EventsExecutor
        executor = EventsExecutor()
        executor.add_node(node)
        executor.add_node(node.stepper)
        # Its spin() dispatches nothing in rclpy 7.1.6 (it never yields the GIL, so not even
        # a timer runs); spin_once() works.
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    else:
        executor = _NodesInOrder()
        executor.add_node(node)
        executor.add_node(node.stepper)
        executor.spin()


def main(args=None) -> int:
    argv = list(sys.argv if args is None else args)
    own = argv[1:argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    if "-h" in own or "--help" in own:
        print(_usage())
        return 0
    try:
        # Large clouds need a bigger shared-memory segment than Fast DDS's default (512 KB),
        # and a publish that does not wait for them to reach every subscriber.
        use_node_profile()
    except DataNotFoundError as exc:
        print(f"cellworld_node: cannot start: {exc}", file=sys.stderr)
        return 2
    keep_large_buffers()  # clouds reuse their pages (allocator.py says why)
    # Ctrl-C: rclpy's handler (installed by init, it calls this one after its own) shuts the
    # context down, which ends the spin. Python's default would also raise KeyboardInterrupt
    # in whatever callback runs then, which the events executor logs as FATAL.
    signal.signal(signal.SIGINT, _second_interrupt_stops_at_once)
    try:
        rclpy.init(args=args)
    except Exception as exc:  # noqa: BLE001 - e.g. a params file that does not parse
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else repr(exc)
        print(f"cellworld_node: cannot start: {first}", file=sys.stderr)
        return 2
    node, code = None, 0
    deadline = _StopDeadline(rclpy.get_default_context())
    started = time.perf_counter()
    try:
        node = CellworldNode()
        node.get_logger().info(f"ready in {time.perf_counter() - started:.2f} s")
        _spin(node)
    except (ConfigError, DataNotFoundError) as exc:
        # A stop while the node makes its entities: rclpy refuses what comes after the
        # context went down, and a parameter's declaration reports that as its value's error
        # (it publishes a parameter event). That is the stop, not a bad configuration.
        if rclpy.ok():
            print(f"cellworld_node: bad configuration: {exc}", file=sys.stderr)
            code = deadline.code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        # a signal can shut the context down while the executor builds its wait set
        if rclpy.ok():
            raise
    finally:
        if node is not None and node.compiling():
            # The loader's compile would hold up the orderly shutdown (a view job waits for
            # numba's compiler lock) and, still running at interpreter teardown, it crashed the
            # process once (SIGSEGV). It has nothing to finish for anyone: end here.
            node.stop_compiling()
            _exit_now(code)
        if node is not None:
            node.destroy_node()
        # a stop that broke the node's construction off (its entities refused once the
        # context is down) leaves the workers it started to nobody
        kill_workers()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
