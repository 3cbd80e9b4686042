"""CameraRig renders the frames asked for in batches: one copy of the world (one ``scene()``)
per batch, every frame of a batch stamped with that copy's time, a frame asked for while a
batch renders in the next batch of the same job, and one camera's failure stopping only that
camera. No node: the rig, a stub renderer and a list of what was published."""

import numpy as np
import pytest

from cellworld_ros.render.scene import Frame, VoxelScene
from cellworld_ros.ros.cameras.rig import CameraRig
from cellworld_ros.ros.cameras.schedule import CameraState
from cellworld_ros.ros.cameras.settings import settings_from_values
from cellworld_ros.ros.messages import sim_time
from cellworld_ros.ros.parameters import CAMERA_FIELDS

NAMES = ("eye0", "eye1", "eye2")


class StubRenderer:
    """Records (camera name by width, scene version) for each frame; ``broken`` widths fail."""

    def __init__(self) -> None:
        self.rendered: list[tuple[int, object]] = []
        self.broken: set[int] = set()
        self.during: callable = lambda: None  # called inside each render

    def render(self, scene, camera) -> Frame:
        width, height = camera.intrinsics.width, camera.intrinsics.height
        self.during()
        if width in self.broken:
            raise RuntimeError(f"camera of width {width} is broken")
        self.rendered.append((width, scene.version))
        return Frame(np.zeros((height, width, 3), np.uint8),
                     np.full((height, width), np.inf, np.float32),
                     np.zeros((height, width), np.uint8))


@pytest.fixture
def rig():
    states = {}
    for i, name in enumerate(NAMES):
        values = {field: spec.default for field, spec in CAMERA_FIELDS.items()}
        values.update(width=16 + i, height=12, position=[0.0, 0.0, 1.0],
                      look_at=[1.0, 1.0, 0.0])  # the width tells the cameras apart
        settings = settings_from_values(name, values)
        states[name] = CameraState(settings, values, settings.pose)
    rig = CameraRig(states)
    stub = StubRenderer()
    rig._renderers.get = lambda name: stub  # noqa: SLF001 - the renderer under the rig
    return rig, stub


class World:
    """scene() as the node's: a copy of the world as it is now, counted."""

    def __init__(self) -> None:
        self.version, self.copies = 0, 0

    def scene(self):
        self.copies += 1
        grid = np.zeros((4, 4, 4), np.uint8)
        return (VoxelScene(grid, (0.0, 0.0, 0.0), 0.1, np.zeros((8, 3), np.uint8),
                           self.version), sim_time(self.version, 0.05))


def _stamps(published, key="image"):
    return {k.split(".")[1]: (m.header.stamp.sec, m.header.stamp.nanosec)
            for k, m in published if k.endswith(f".{key}")}


def test_the_frames_asked_for_render_from_one_copy_of_the_world(rig):
    rig, stub = rig
    world, published = World(), []
    world.version = 7
    starts = [rig.ask(name, 7, "world") for name in NAMES]
    assert starts == [True, False, False]  # one job for all three
    assert all(rig.waiting(name) for name in NAMES)
    rig.frames_job(world.scene, lambda k, m: published.append((k, m)),
                   lambda name, exc: pytest.fail(f"{name}: {exc}"))()
    assert world.copies == 1
    assert sorted(stub.rendered) == [(16, 7), (17, 7), (18, 7)]
    assert set(_stamps(published).values()) == {(0, 350_000_000)}  # step 7, each frame
    assert not any(rig.waiting(name) for name in NAMES)
    assert rig.ask("eye0", 8, "world")  # nothing runs now: the next ask starts a job


def test_a_frame_asked_for_during_a_batch_goes_into_the_next_with_a_newer_world(rig):
    rig, stub = rig
    world, published = World(), []
    rig.ask("eye0", 0, "world")

    def world_steps_and_eye1_asks():  # while eye0 renders, the world steps, eye1 is due
        if not stub.rendered:
            world.version = 1
            assert not rig.ask("eye1", 1, "world")  # the running job takes it
    stub.during = world_steps_and_eye1_asks
    rig.frames_job(world.scene, lambda k, m: published.append((k, m)),
                   lambda name, exc: pytest.fail(f"{name}: {exc}"))()
    assert world.copies == 2
    assert stub.rendered == [(16, 0), (17, 1)]  # each shows the world of its own copy
    assert _stamps(published) == {"eye0": (0, 0), "eye1": (0, 50_000_000)}


def test_a_failing_camera_is_reported_and_the_others_go_on(rig):
    rig, stub = rig
    world, published, failed = World(), [], []
    stub.broken = {17}
    for name in NAMES:
        rig.ask(name, 0, "world")
    rig.frames_job(world.scene, lambda k, m: published.append((k, m)),
                   lambda name, exc: failed.append((name, str(exc))))()
    assert failed == [("eye1", "camera of width 17 is broken")]
    assert sorted(_stamps(published)) == ["eye0", "eye2"]


def test_a_job_that_dies_leaves_the_rig_ready_for_the_next(rig):
    rig, _ = rig

    def publish(key, msg):
        raise KeyboardInterrupt  # not an Exception: escapes the frame's own handling
    rig.ask("eye0", 0, "world")
    with pytest.raises(KeyboardInterrupt):
        rig.frames_job(World().scene, publish, lambda name, exc: None)()
    assert rig.ask("eye1", 0, "world")  # not stuck busy: this ask starts a job again
