"""Scenes build the worlds they describe; numba runs on the thread-safe OpenMP layer."""

import numpy as np
import pytest

from cellworld_ros.core import (SceneError, Simulation, build_world, find_scene, load_scene,
                                scene_from_dict, threading_layer)
from worlds import ROOT

SCENES = ROOT / "config" / "scenes"


@pytest.mark.parametrize("name", sorted(p.stem for p in SCENES.glob("*.yaml")))
def test_every_shipped_scene_builds_and_steps(table, name):
    scene = load_scene(find_scene(name, SCENES))
    sim = Simulation(build_world(scene, table), table)
    sim.step(5)
    assert sim.world.shape == scene.size and sim.balanced()


def test_island_has_every_element_the_paper_shows(table):
    world = build_world(load_scene(SCENES / "island.yaml"), table)
    counts = np.bincount(world.grid.ravel(), minlength=6)
    assert world.shape == (128, 128, 64)
    assert all(counts[1:6] > 0), f"stone, sand, water, lava and steam all present: {counts}"


def test_world_size_override_keeps_the_scene_look(table):
    scene = load_scene(SCENES / "island.yaml")
    small = build_world(scene, table, size=(64, 64, 32), seed=9)
    assert small.shape == (64, 64, 32) and small.seed == 9
    assert all(np.bincount(small.grid.ravel(), minlength=6)[1:6] > 0)


@pytest.mark.parametrize("document, message", [
    ({"size": [1, 4, 4]}, "size must be three integers >= 2"),
    ({"size": [4, 4, 4], "voxel_size": 0}, "voxel_size"),
    ({"size": [4, 4, 4], "fills": [{"cube": {}}]}, "fills\\[0\\] must be one of"),
    ({"size": [4, 4, 4], "fills": [{"box": {"element": "sand", "min": [0, 0, 0], "max": [1, 1, 1],
                                            "colour": 1}}]}, "unknown keys"),
    ({"size": [4, 4, 4], "seed": -1}, "seed"),
])
def test_bad_scene_is_named(document, message):
    with pytest.raises(SceneError, match=message):
        scene_from_dict(document, name="bad", source="bad.yaml")


def test_unknown_scene_lists_the_known_ones():
    with pytest.raises(SceneError, match="island"):
        find_scene("atlantis", SCENES)


def test_unknown_element_in_a_scene_is_named(table):
    scene = scene_from_dict({"size": [4, 4, 4], "fills": [{"box": {
        "element": "mud", "min": [0, 0, 0], "max": [1, 1, 1]}}]}, name="bad")
    with pytest.raises(SceneError, match="unknown element 'mud'"):
        build_world(scene, table)


def test_numba_uses_the_openmp_threading_layer(table):
    sim = Simulation(build_world(load_scene(SCENES / "empty_box.yaml"), table), table)
    sim.step()
    assert threading_layer() == "omp"


def test_threads_for_gives_a_small_grid_one_thread_and_gives_the_count_back():
    from cellworld_ros.core.jit import PARALLEL_MIN_CELLS, max_threads, set_threads, threads, \
        threads_for
    if max_threads() < 2:
        pytest.skip("needs two threads")
    set_threads(2)
    try:
        with threads_for(PARALLEL_MIN_CELLS - 1):
            assert threads() == 1
        assert threads() == 2
        with threads_for(PARALLEL_MIN_CELLS):
            assert threads() == 2  # a large grid keeps the caller's count
        with pytest.raises(KeyError), threads_for(10):
            raise KeyError("raised inside")
        assert threads() == 2, "an exception inside gives the count back too"
        set_threads(1)
        with threads_for(10):
            assert threads() == 1
        assert threads() == 1
        set_threads(2)
        block = threads_for(10)
        with block, pytest.raises(RuntimeError, match="entered already"), block:
            pass
        assert threads() == 2, "the refused entry leaves the count to the first one's exit"
    finally:
        set_threads(max_threads())
