"""Agents in small scenes (docs/agents.md): motion, tools, edits around bodies, refusals.

Each scene is judged at one instant: where the body and the matter are right after the steps.
"""

import math

import numpy as np
import pytest

from cellworld_ros.core import (EditError, Simulation, box, cells, element_table_from_dict,
                                load_snapshot, save_snapshot)
from worlds import ELEMENTS, make_sim

STONE, SAND, WATER, LAVA, STEAM, AGENT = 1, 2, 3, 4, 5, 6


def floor_world(shape=(10, 4, 8)) -> np.ndarray:
    grid = np.zeros(shape, np.uint8)
    grid[:, :, 0] = STONE
    return grid


def body_cells(sim: Simulation, name: str) -> np.ndarray:
    (x0, y0, z0), (x1, y1, z1) = sim.agent(name).cells
    return sim.world.grid[x0:x1 + 1, y0:y1 + 1, z0:z1 + 1]


def test_the_default_table_defines_agent_as_a_solid_with_no_rules(table):
    agent = table.by_name("agent")
    assert agent.state == "solid" and agent.rules == ()


def test_a_table_without_agent_refuses_agents(table):
    import yaml
    document = yaml.safe_load(ELEMENTS.read_text())
    document["elements"] = [e for e in document["elements"] if e["name"] != "agent"]
    plain = element_table_from_dict(document)
    sim = make_sim(floor_world(), plain)
    with pytest.raises(EditError, match="no 'agent' element"):
        sim.add_agent("scout", (1, 1, 1))
    assert sim.agents() == []


def test_an_agent_walks_into_water_and_the_water_closes_behind_it(table):
    grid = floor_world()
    grid[:, :, 1:3] = WATER
    grid[1, 1, 1:3] = 0  # where the body goes
    sim = make_sim(grid, table)
    sim.add_agent("swimmer", (1, 1, 1))
    water = sim.counts()[WATER]
    sim.act("swimmer", "forward")
    sim.step()
    assert sim.agent("swimmer").cells == ((2, 1, 1), (2, 1, 2))
    assert (sim.world.grid[1, 1, 1:3] == WATER).all(), "the water did not close in behind"
    assert (body_cells(sim, "swimmer") == AGENT).all()
    assert sim.counts()[WATER] == water and sim.balanced()


@pytest.mark.parametrize("wall, actions, lands", [
    (1, ["forward"], (2, 1, 2)),                          # a one-cell step is climbed
    (2, ["forward"], (1, 1, 1)),                          # two cells stop a walk ...
    (2, ["jump", "forward"], (2, 1, 3)),                  # ... a jump then a step-up climbs them
    (3, ["jump", "forward", "noop", "noop"], (1, 1, 1)),  # three cells stop it
])
def test_steps_walls_and_jumps(table, wall, actions, lands):
    grid = floor_world()
    grid[2:, :, 1:1 + wall] = STONE
    sim = make_sim(grid, table)
    sim.add_agent("climber", (1, 1, 1))
    for action in actions:
        sim.act("climber", action)
        sim.step()
    assert sim.agent("climber").cells[0] == lands
    if lands[0] == 1 and actions[-1] == "forward":
        assert sim.agent("climber").blocked == {"element": "stone", "cell": (2, 1, 1)}
    assert sim.balanced()


def test_an_agent_walks_off_a_ledge_and_falls_to_the_floor(table):
    grid = floor_world()
    grid[:3, :, 1:4] = STONE  # a ledge three cells high
    sim = make_sim(grid, table)
    sim.add_agent("walker", (2, 1, 4))
    sim.act("walker", "forward")
    sim.step()
    state = sim.agent("walker")
    assert state.cells[0] == (3, 1, 3) and not state.supported  # off the edge, one cell down
    sim.step()
    assert sim.agent("walker").cells[0] == (3, 1, 2)  # one cell a step
    sim.step(5)
    state = sim.agent("walker")
    assert state.cells[0] == (3, 1, 1) and state.supported and state.moved == (0, 0, 0)


def test_sand_poured_on_a_wide_agent_rests_on_its_head(table):
    grid = floor_world((9, 9, 10))
    sim = make_sim(grid, table)
    sim.add_agent("table", (3, 3, 1), size=(3, 3, 2))
    sim.spawn(cells([4, 4, 7]), "sand")
    sim.step(60)
    assert sim.world.grid[4, 4, 3] == SAND, "the sand did not rest on the agent's head"
    assert (body_cells(sim, "table") == AGENT).all() and sim.agent("table").cells[0] == (3, 3, 1)


def test_two_agents_walking_at_each_other_stop_without_overlapping(table):
    sim = make_sim(floor_world(), table)
    sim.add_agent("east", (1, 1, 1), yaw=0.0)
    sim.add_agent("west", (6, 1, 1), yaw=math.pi)
    for _ in range(8):
        sim.act("east", "forward")
        sim.act("west", "forward")
        sim.step()
    east, west = sim.agent("east"), sim.agent("west")
    assert east.cells[0][0] + 1 == west.cells[0][0], (east.cells, west.cells)
    assert east.blocked["element"] == "agent" and west.blocked["element"] == "agent"
    assert (sim.world.grid == AGENT).sum() == 4


def test_edits_over_an_agent_leave_its_cells_alone(table):
    sim = make_sim(floor_world(), table)
    sim.add_agent("bystander", (4, 1, 1))
    everything = box([0, 0, 0], [1, 0.4, 0.8])
    replaced = sim.spawn(everything, "sand", mode="replace")
    assert (body_cells(sim, "bystander") == AGENT).all()
    assert replaced.changed == 10 * 4 * 8 - 2 and replaced.skipped == 2
    removed = sim.remove(everything)
    assert (body_cells(sim, "bystander") == AGENT).all() and removed.skipped == 2
    sim.spawn(everything, "water")
    cleared = sim.clear()
    assert (body_cells(sim, "bystander") == AGENT).all()
    assert (sim.world.grid != 0).sum() == 2 and cleared.skipped == sim.world.grid.size - cleared.changed
    with pytest.raises(EditError, match="agent"):
        sim.spawn(box([0, 0, 0], [0.1, 0.1, 0.1]), "agent")
    with pytest.raises(EditError, match="agent"):
        sim.remove(everything, "agent")
    assert sim.balanced()


def test_an_agent_digs_a_tunnel_through_a_hill_and_walks_through_it(table):
    grid = floor_world((12, 3, 8))
    grid[4:8, :, 1:6] = SAND
    grid[5:7, :, 1:3] = STONE  # a stone core at the height of the body
    sim = make_sim(grid, table)
    sim.add_agent("miner", (2, 1, 1))
    dug = 0
    for _ in range(7):  # x = 2 to 9, through the hill (x = 4 to 7)
        dug += sim.dig("miner", "front", count=2).dug
        sim.act("miner", "forward")
        sim.step()
    state = sim.agent("miner")
    assert state.cells[0] == (9, 1, 1), state
    assert state.carried.get("stone", 0) == 4 and dug == sum(state.carried.values())
    assert sim.balanced()


def test_an_agent_carries_water_onto_lava_and_the_ledger_books_the_stone(table):
    grid = floor_world((10, 3, 6))
    grid[:, (0, 2), 1:4] = STONE  # a corridor along x at y = 1
    grid[6, 1, 1] = STONE  # a lip that keeps the lava in its basin
    grid[7:, 1, 1] = LAVA
    grid[3, 1, 1] = WATER
    sim = make_sim(grid, table)
    sim.add_agent("firefighter", (2, 1, 1))
    assert sim.dig("firefighter", "front").per_element == {"water": 1}
    for _ in range(3):
        sim.act("firefighter", "forward")
        sim.step()
    assert sim.agent("firefighter").cells[0] == (5, 1, 1)
    placed = sim.place("firefighter", cells([7, 1, 2]), reach=2)
    assert placed.placed == 1 and placed.carried == 0
    sim.step(4)
    ledger = sim.world.ledger
    assert ledger.produced[STONE] == 2 and ledger.consumed[WATER] == 1 \
        and ledger.consumed[LAVA] == 1
    assert sim.balanced()


def test_dig_stops_at_capacity(table):
    grid = floor_world()
    grid[2:, :, 1:4] = SAND
    sim = make_sim(grid, table)
    sim.add_agent("small", (1, 1, 1), capacity=3)
    assert sim.dig("small", "front", count=2).dug == 2
    result = sim.dig("small", box([0, 0, 0], [0.25, 0.25, 0.25]), count=10)
    assert result.dug == 1 and result.carried == 3
    assert sim.dig("small", "front", count=10).dug == 0
    assert sim.agent("small").carried == {"sand": 3} and sim.balanced()


def test_place_of_an_element_not_carried_is_refused_and_changes_nothing(table):
    grid = floor_world()
    grid[2, 1, 1] = SAND
    sim = make_sim(grid, table)
    sim.add_agent("builder", (1, 1, 1))
    sim.dig("builder")
    before = sim.state_hash()
    with pytest.raises(EditError, match="carries no water"):
        sim.place("builder", element="water")
    with pytest.raises(EditError, match="unknown element"):
        sim.place("builder", element="gold")
    assert sim.state_hash() == before
    assert sim.place("builder", "above").placed == 1 and sim.world.grid[1, 1, 3] == SAND


def test_dig_order_is_nearest_then_highest_and_place_order_lowest_first(table):
    grid = floor_world()
    grid[2, 1, 1:3] = SAND
    sim = make_sim(grid, table)
    sim.add_agent("orderly", (1, 1, 1))
    assert sim.dig("orderly").dug == 1
    assert sim.world.grid[2, 1, 2] == 0 and sim.world.grid[2, 1, 1] == SAND  # highest first
    sim.dig("orderly")
    sim.place("orderly")
    assert sim.world.grid[2, 1, 1] == SAND and sim.world.grid[2, 1, 2] == 0  # lowest first


def test_removing_an_agent_puts_what_it_carried_back(table):
    grid = floor_world()
    grid[2:5, :, 1:3] = SAND
    sim = make_sim(grid, table)
    sim.add_agent("porter", (1, 1, 1))
    sim.dig("porter", box([0.2, 0.0, 0.1], [0.4, 0.25, 0.25]), count=5, reach=2)
    assert sim.agent("porter").carried == {"sand": 5}
    sand = sim.counts()[SAND]
    result = sim.remove_agent("porter")
    assert result.returned == 5 and result.lost == 0
    assert sim.counts()[SAND] == sand + 5 and sim.counts()[AGENT] == 0
    assert sim.world.ledger.removed[AGENT] == 2 and sim.balanced() and sim.agents() == []


def test_what_does_not_fit_back_is_booked_as_removed(table):
    grid = np.full((12, 12, 12), STONE, np.uint8)
    grid[5, 5, 5:7] = 0
    sim = make_sim(grid, table)
    sim.add_agent("buried", (5, 5, 5))
    assert sim.dig("buried", "front", count=4, reach=2).dug == 4
    sim.spawn(cells([6, 5, 5, 6, 5, 6, 7, 5, 5, 7, 5, 6]), "stone")  # the hole closes again
    removed_before = sim.world.ledger.removed[STONE]
    result = sim.remove_agent("buried")
    assert result.returned == 2 and result.lost == 2  # only the body's two cells are free
    assert sim.world.ledger.removed[STONE] == removed_before + 2
    assert not (sim.world.grid == 0).any() and sim.balanced()


@pytest.mark.parametrize("call, match", [
    (lambda s: s.add_agent("scout", (4, 1, 1)), "exists already"),
    (lambda s: s.add_agent("9lives", (6, 1, 1)), "not valid"),
    (lambda s: s.add_agent("a/b", (6, 1, 1)), "not valid"),
    (lambda s: s.add_agent("x" * 65, (6, 1, 1)), "not valid"),
    (lambda s: s.add_agent("other", (6, 1, 0)), r"cell \[6, 1, 0\] of the new body holds stone"),
    (lambda s: s.add_agent("other", (4, 1, 2)), r"cell \[4, 1, 2\] of the new body holds agent"),
    (lambda s: s.add_agent("other", (9, 1, 1), size=(2, 1, 2)), "reaches outside the world"),
    (lambda s: s.add_agent("other", (0, 0, 1), size=(1, 1, 99)), "from 1 to 10"),
    (lambda s: s.add_agent("other", (6, 1, 1), yaw=float("nan")), "finite"),
    (lambda s: s.add_agent("other", (6, 1, 1), capacity=10**7), "capacity"),
    (lambda s: s.add_agent("other", (6.5, 1, 1)), "whole numbers"),
    (lambda s: s.command("scout", forward=float("inf")), "finite"),
    (lambda s: s.command("scout", forward=2.0), "below 2.0"),
    (lambda s: s.command("nobody", forward=1.0), "no agent named 'nobody'"),
    (lambda s: s.command_fixed("scout", 2**17, 0, 0, False), "forward must be a whole number"),
    (lambda s: s.command_fixed("scout", 0, 0, 0.5, False), "turn must be a whole number"),
    (lambda s: s.act("scout", "fly"), "unknown action"),
    (lambda s: s.act_all([1, 2]), "1 action codes"),
    (lambda s: s.dig("scout", count=0), "count"),
    (lambda s: s.dig("scout", count=10**9), "count"),
    (lambda s: s.dig("scout", "sideways"), "unknown target"),
    (lambda s: s.dig("scout", cells([8, 1, 1])), "reach is 1"),
    (lambda s: s.place("scout"), "carries nothing"),
    (lambda s: s.remove_agent("nobody"), "no agent named"),
    (lambda s: s.observe_voxels("scout", 0), "k"),
])
def test_bad_agent_requests_are_refused_and_change_nothing(table, call, match):
    sim = make_sim(floor_world(), table)
    sim.add_agent("scout", (4, 1, 1))
    before = sim.state_hash()
    with pytest.raises(EditError, match=match):
        call(sim)
    assert sim.state_hash() == before and sim.agents() == ["scout"]


def test_velocity_commands_move_by_progress_and_turn(table):
    sim = make_sim(floor_world((10, 10, 4)), table)
    sim.add_agent("driver", (2, 2, 1))
    sim.command("driver", forward=0.5)
    assert sim.agent("driver").command_fixed == (32768, 0, 0, False)
    sim.step(4)
    assert sim.agent("driver").cells[0] == (4, 2, 1)  # half a cell a step
    sim.command("driver", turn=math.pi / 2)
    sim.step()
    assert sim.agent("driver").front == (0, 1)
    sim.command("driver", lateral=1.0)  # +y is left: facing +y, left is -x
    sim.step(2)
    assert sim.agent("driver").cells[0] == (2, 2, 1)
    sim.command("driver")
    sim.step(3)
    assert sim.agent("driver").cells[0] == (2, 2, 1) and sim.agent("driver").moved == (0, 0, 0)


def test_yaw_picks_the_front_with_diagonals_going_to_x(table):
    sim = make_sim(floor_world((10, 10, 4)), table)
    for n, (yaw, front) in enumerate([(0.0, (1, 0)), (math.pi / 4, (1, 0)),
                                      (math.pi / 4 + 0.01, (0, 1)), (3 * math.pi / 4, (-1, 0)),
                                      (-math.pi / 4, (1, 0)), (-math.pi / 2, (0, -1))]):
        assert sim.add_agent(f"a{n}", (n, 0, 1), yaw=yaw).front == front, yaw


def test_egocentric_voxels_turn_with_the_front(table):
    grid = floor_world((9, 9, 5))
    grid[5, 4, 1] = SAND  # one cell in +x of the body
    sim = make_sim(grid, table)
    sim.add_agent("looker", (4, 4, 1))
    view = sim.observe_voxels("looker", k=3)
    assert view[1, 1, 1] == AGENT and view[2, 1, 1] == SAND and view[1, 1, 0] == STONE
    sim.act("looker", "turn_left")  # now +x is on its right
    sim.step()
    view = sim.observe_voxels("looker", k=3)
    assert view[1, 0, 1] == SAND and view[2, 1, 1] == 0
    assert sim.observe_voxels("looker", k=11)[0, 0, 0] == table.wall  # outside the world
    np.testing.assert_array_equal(sim.observe_all_voxels(k=3)[0], view)


def _view_cell_by_cell(grid, row, k, wall):
    """observe_voxels' definition, one cell at a time."""
    from cellworld_ros.core.kernels import agents as kernel
    fx, fy = ((1, 0), (0, 1), (-1, 0), (0, -1))[kernel.front_quadrant(int(row[kernel.YAW]))]
    centre = [int(row[kernel.X + c]) + (int(row[kernel.W + c]) - 1) // 2 for c in range(3)]
    view = np.empty((k, k, k), np.uint8)
    for u, v, w in np.ndindex(k, k, k):
        du, dv, dw = u - k // 2, v - k // 2, w - k // 2
        cell = (centre[0] + du * fx - dv * fy, centre[1] + du * fy + dv * fx, centre[2] + dw)
        inside = all(0 <= c < n for c, n in zip(cell, grid.shape))
        view[u, v, w] = grid[cell] if inside else wall
    return view


def test_voxel_views_equal_the_cell_by_cell_definition():
    """Random grids, bodies (some partly or wholly outside on any axis), headings and sizes;
    the views written into contiguous and strided outputs from contiguous and strided grids
    (the kernel copies each column's run of z as one block where its last axis is contiguous:
    two words for a run of 8 to 16 cells, one memcpy otherwise; worlds up to 20 cells high
    give runs of every length from 1 to 21)."""
    from cellworld_ros.core.kernels import agents as kernel
    rng = np.random.default_rng(30)
    for trial in range(300):
        shape = tuple(int(n) for n in rng.integers(1, 21, 3))
        grid = rng.integers(1, 250, shape).astype(np.uint8)
        row = np.zeros((1, kernel.COLUMNS), np.int64)
        for c, n in enumerate(shape):
            row[0, kernel.X + c] = rng.integers(-4, n + 4)
            row[0, kernel.W + c] = rng.integers(1, 4)
        row[0, kernel.YAW] = rng.integers(0, kernel.ONE)
        k = int(rng.choice([1, 3, 5, 9, 15, 17, 21]))
        expected = _view_cell_by_cell(grid, row[0], k, 255)
        strided_grid = np.repeat(grid, 2, axis=2)[:, :, ::2]  # the same cells, z stride 2
        for source in (grid, strided_grid):
            out = np.zeros((k, k, k), np.uint8)
            kernel.observe_voxels(source, row, 0, k, 255, out)
            np.testing.assert_array_equal(out, expected, err_msg=f"trial {trial}")
            strided = np.zeros((k, k, 2 * k), np.uint8)[:, :, ::2]
            kernel.observe_voxels(source, row, 0, k, 255, strided)
            np.testing.assert_array_equal(strided, expected, err_msg=f"trial {trial}")


def test_snapshots_carry_agents_and_old_snapshots_still_load(table, tmp_path):
    grid = floor_world()
    grid[3, 1, 1] = SAND
    sim = make_sim(grid, table)
    sim.add_agent("saved", (2, 1, 1), yaw=0.3, capacity=7)
    sim.dig("saved")
    sim.command("saved", forward=0.25)
    sim.step(3)
    digest = save_snapshot(tmp_path / "w.npz", sim.world, table)
    world, loaded_table, header = load_snapshot(tmp_path / "w.npz")
    assert header["version"] == 2 and world.agents.names == ["saved"]
    resumed = Simulation(world, loaded_table)
    assert resumed.state_hash() == digest == sim.state_hash()
    assert resumed.agent("saved") == sim.agent("saved")
    sim.step(5)
    resumed.step(5)
    assert resumed.state_hash() == sim.state_hash()


def test_a_world_without_agents_keeps_its_state_hash_through_a_version_1_snapshot(table, tmp_path):
    import json
    import zipfile
    sim = make_sim(floor_world(), table)
    sim.step(3)
    save_snapshot(tmp_path / "new.npz", sim.world, table)
    # the same file as the code before agents wrote it: version 1, no agents in the header
    with zipfile.ZipFile(tmp_path / "new.npz") as source, \
            zipfile.ZipFile(tmp_path / "old.npz", "w") as target:
        for item in source.infolist():
            data = source.read(item)
            if item.filename == "header.npy":
                arrays = np.load(tmp_path / "new.npz")
                header = json.loads(arrays["header"].tobytes().decode())
                header["version"] = 1
                del header["agents"]
                import io
                buffer = io.BytesIO()
                np.save(buffer, np.frombuffer(json.dumps(header).encode(), np.uint8))
                data = buffer.getvalue()
            target.writestr(item, data)
    world, _, header = load_snapshot(tmp_path / "old.npz")
    assert header["version"] == 1 and len(world.agents) == 0
    assert Simulation(world, table).state_hash() == sim.state_hash()


def test_scene_agents_stand_on_the_ground_and_reset_to_their_poses(table):
    from cellworld_ros.core import build_world, scene_from_dict
    scene = scene_from_dict({"size": [12, 12, 12], "fills": [
        {"box": {"element": "stone", "min": [0, 0, 0], "max": [1, 1, 0.3]}}],
        "agents": [{"name": "scout", "cell": [3, 3]}, {"name": "flyer", "cell": [6, 6, 9],
                                                       "size": [2, 2, 2], "capacity": 5}]},
        name="agents")
    sim = Simulation(build_world(scene, table), table)
    assert sim.agents() == ["flyer", "scout"]
    assert sim.agent("scout").cells[0] == (3, 3, 4) and sim.agent("scout").supported
    assert sim.agent("flyer").capacity == 5 and not sim.agent("flyer").supported
    assert sim.balanced() and sim.world.ledger.spawned[AGENT] == 2 + 8
    with pytest.raises(Exception, match=r"agents\[0\]"):
        build_world(scene_from_dict({"size": [4, 4, 4], "agents": [{"name": "a", "cell": [0, 0, -1]}]},
                                    name="bad"), table)


def test_whole_number_checks_take_plain_ints_as_the_float_path_does():
    """check_integers' fast path for tuples and lists of plain ints gives what the float64
    path gives and refuses what it refuses (out of range, bools, floats, wrong counts)."""
    from cellworld_ros.core.agents import check_integers
    for values in ([3, 0, 7], (0, -5, 2**40), (1, 1, 1), [2**40 + 1, 0, 0], (True, 1, 1),
                   [1.0, 2, 3], (1, 2), [1, 2, 3, 4], (-(2**40) - 1, 0, 0), np.array([1, 2, 3])):
        try:
            fast = check_integers("cell", values, 3, -(2**40), 2**40)
        except EditError as error:
            fast = str(error)
        try:
            slow = check_integers("cell", np.asarray(values, dtype=object), 3, -(2**40), 2**40)
        except EditError as error:
            slow = str(error)
        assert fast == slow and type(fast) is type(slow), values
        assert isinstance(fast, str) or all(type(v) is int for v in fast)


def test_bodies_added_out_of_name_order_keep_their_rows(table):
    sim = make_sim(floor_world((10, 10, 4)), table)
    for n, name in enumerate(["c", "a", "d", "b"]):
        sim.add_agent(name, (n, 0, 1), capacity=10 + n)
    agents = sim.world.agents
    assert agents.names == ["a", "b", "c", "d"]
    assert [sim.agent(x).cells[0] for x in agents.names] == [(1, 0, 1), (3, 0, 1), (0, 0, 1),
                                                            (2, 0, 1)]
    assert [sim.agent(x).capacity for x in agents.names] == [11, 13, 10, 12]
    assert agents.ints.dtype == agents.carried.dtype == agents.tool.dtype == np.int64
    assert agents.carried.shape == agents.tool.shape == (4, sim.table.size)
    assert not agents.carried.any() and not agents.tool.any()


def test_ids_the_table_does_not_define_are_found_below_and_above_its_largest():
    from cellworld_ros.core.ledger import undefined_ids
    grid = np.zeros((4, 4, 4), np.uint8)
    assert undefined_ids(grid, [0, 1, 3]) == []
    grid[0, 0, 0], grid[1, 1, 1] = 3, 1
    assert undefined_ids(grid, [0, 1, 3]) == []
    grid[2, 2, 2] = 2  # a gap in the table's ids
    assert undefined_ids(grid, [0, 1, 3]) == [2]
    assert undefined_ids((grid == 1).astype(np.uint8), [0, 2]) == [1]  # below the largest defined
    assert undefined_ids(np.where(grid == 2, 2, 0).astype(np.uint8), [0, 1, 3]) == [2]
    grid[3, 3, 3] = 200
    assert undefined_ids(grid, iter([0, 1, 3])) == [2, 200]
    assert undefined_ids(np.zeros((0, 4, 4), np.uint8), [0]) == []


def test_add_body_is_add_agent_without_the_state(table):
    one, other = make_sim(floor_world(), table), make_sim(floor_world(), table)
    state = one.add_agent("b", (2, 1, 1), yaw=0.3, capacity=7)
    assert other.add_body("b", (2, 1, 1), yaw=0.3, capacity=7) == 0
    assert other.add_body("a", (5, 1, 1)) == 0  # name order
    assert other.agent("b") == state
    one.add_agent("a", (5, 1, 1))
    assert one.state_hash() == other.state_hash()
