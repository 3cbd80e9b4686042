"""The three invariants of rules.md: conservation, determinism, locality."""

import numpy as np
import pytest

from cellworld_ros.core import box, cells, count_elements, points, set_threads, sphere
from worlds import make_sim, random_grid


def test_ledger_balances_after_every_step_and_every_random_edit(table):
    rng = np.random.default_rng(7)
    sim = make_sim(random_grid((16, 14, 12), table, 0.35, 7), table, seed=7)
    names = [e.name for e in table.elements if e.id and e.name != "agent"]  # edits refuse agent
    nonvacuum = int((sim.world.grid != 0).sum())
    edits = 0
    for step in range(3000):
        before = count_elements(sim.world.grid, table.size)
        sim.step()
        after = count_elements(sim.world.grid, table.size)
        assert sim.balanced(), f"ledger out of balance after step {step}"
        # without edits the number of non-vacuum cells never changes
        assert after[1:].sum() == before[1:].sum() == nonvacuum
        if step % 25 == 0:
            lo = rng.uniform(-0.3, 1.4, 3)
            region = [box(lo, lo + rng.uniform(0, 0.5, 3)),
                      sphere(rng.uniform(0, 1.6, 3), rng.uniform(0, 0.4)),
                      cells(rng.integers(-2, 17, size=30)),
                      points(rng.uniform(-0.2, 1.8, size=30))][step // 25 % 4]
            try:
                if rng.random() < 0.5:
                    sim.spawn(region, str(rng.choice(names)), str(rng.choice(["fill", "replace"])))
                else:
                    sim.remove(region, None if rng.random() < 0.5 else str(rng.choice(names)))
                edits += 1
            except Exception as exc:  # a region wholly outside is refused: world unchanged
                assert "outside" in str(exc) or "no cell" in str(exc)
            assert sim.balanced(), f"ledger out of balance after the edit at step {step}"
            nonvacuum = int((sim.world.grid != 0).sum())
    assert edits > 80
    assert sim.world.ledger.produced.sum() > 0, "the scene should have reacted"


def test_many_steps_in_one_call_book_every_reaction(table):
    """step(n) books its reactions once, at the end: the same ledger as n calls of step()."""
    at_once = make_sim(random_grid((16, 14, 12), table, 0.35, 8), table, seed=8)
    one_by_one = make_sim(random_grid((16, 14, 12), table, 0.35, 8), table, seed=8)
    at_once.step(300)
    for _ in range(300):
        one_by_one.step()
    assert at_once.world.ledger.produced.sum() > 0, "the scene should have reacted"
    assert at_once.balanced()
    np.testing.assert_array_equal(at_once.world.ledger.produced, one_by_one.world.ledger.produced)
    np.testing.assert_array_equal(at_once.world.ledger.consumed, one_by_one.world.ledger.consumed)


def _run(grid, table, steps, threads, skip, seed=5):
    set_threads(threads)
    try:
        sim = make_sim(grid, table, seed=seed, skip_settled=skip)
        hashes = []
        for _ in range(steps):
            sim.step()
            hashes.append(sim.state_hash())
        return hashes
    finally:
        set_threads(2)


@pytest.mark.parametrize("scene", ["storm", "settling"])
def test_bit_identical_with_one_or_two_threads_and_with_or_without_skipping(table, scene):
    if scene == "storm":
        grid = random_grid((40, 36, 33), table, 0.3, 11)
    else:  # mostly settled: the settled-tile cache skips most of it
        grid = np.zeros((48, 40, 32), np.uint8)
        grid[:, :, :6] = 1
        grid[:, :, 6:9] = 2
        grid[20:28, 10:18, 20:26] = 3
        grid[5:8, 30:33, 25:28] = 5
        grid[30:34, 30:34, 12:16] = 4
    runs = [_run(grid, table, 300, threads, skip) for threads in (1, 2) for skip in (True, False)]
    for other in runs[1:]:
        for step, (a, b) in enumerate(zip(runs[0], other)):
            assert a == b, f"runs diverge at step {step}"


@pytest.mark.parametrize("workers", [1, 3, 5, 64, 100])
def test_same_world_whatever_the_number_of_workers(table, monkeypatch, workers):
    """The kernel's workers split the groups of tiles among them (and take over what another
    has left): the world never depends on how many there are, fewer or more than threads."""
    from cellworld_ros.core import simulation
    grid = random_grid((72, 68, 20), table, 0.3, 12)  # 9 x 9 columns of tiles: > GROUPS
    reference = make_sim(grid, table, seed=6)
    reference.step(60)
    monkeypatch.setattr(simulation, "threads", lambda: workers)
    sim = make_sim(grid, table, seed=6)
    sim.step(60)
    assert sim.state_hash() == reference.state_hash()
    assert sim.block_paths() == reference.block_paths()
    np.testing.assert_array_equal(sim.world.ledger.produced, reference.world.ledger.produced)


def test_same_seed_same_edits_same_world_different_seed_differs(table):
    grid = random_grid((20, 20, 20), table, 0.3, 2)

    def run(seed):
        sim = make_sim(grid, table, seed=seed)
        for step in range(200):
            if step == 50:
                sim.spawn(box([0.5, 0.5, 1.5], [1.5, 1.5, 1.9]), "sand")
            sim.step()
        return sim.state_hash()

    assert run(3) == run(3)
    assert run(3) != run(4)


def _dilate(mask):
    out = mask.copy()
    padded = np.pad(mask, 1)
    n = mask.shape
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dz in (-1, 0, 1):
                out |= padded[1 + dx:1 + dx + n[0], 1 + dy:1 + dy + n[1], 1 + dz:1 + dz + n[2]]
    return out


def test_nothing_moves_more_than_one_cell_per_axis_per_step(table):
    # sparse single voxels of elements that do not react with each other (stone, sand, lava,
    # steam): no cell of an element may appear beyond one cell of where that element was
    rng = np.random.default_rng(3)
    grid = np.zeros((30, 30, 30), np.uint8)
    sites = rng.choice(10 ** 3, size=40, replace=False)
    for s, element in zip(sites, rng.choice([1, 2, 4, 5], size=40)):
        i, j, k = np.unravel_index(s, (10, 10, 10))
        grid[3 * i + 1, 3 * j + 1, 3 * k + 1] = element
    assert_local(make_sim(grid, table, seed=3))
    # and in a crowded world
    assert_local(make_sim(random_grid((20, 20, 20), table, 0.5, 4, ids=[1, 2, 4, 5]), table,
                          seed=4))


def assert_local(sim, steps=200, elements=(1, 2, 4, 5)):
    for _ in range(steps):
        before = sim.world.grid.copy()
        sim.step()
        for element in elements:
            assert not ((sim.world.grid == element) & ~_dilate(before == element)).any()


@pytest.mark.parametrize("shape", [(1, 1, 1), (32, 32, 16), (64, 64, 16), (65, 64, 17)],
                         ids=["one cell", "one chunk (counted on the calling thread)",
                              "exactly one chunk", "several chunks (the parallel count)"])
def test_cells_are_counted_per_element_on_either_side_of_the_chunk(table, shape):
    grid = np.random.default_rng(3).integers(0, 256, shape).astype(np.uint8)
    want = np.bincount(grid.ravel(), minlength=256)[:table.size]
    np.testing.assert_array_equal(count_elements(grid, table.size), want)


def test_reactions_book_from_per_group_or_one_group_counts_and_refuse_short_ones(table):
    from cellworld_ros.core.ledger import Ledger
    consumes, produces = table.reaction_consumes, table.reaction_produces
    reactions = consumes.shape[0]
    counts = np.arange(3 * reactions, dtype=np.int64).reshape(3, reactions)
    per_group, one_group = (Ledger.opened_on(np.zeros((2, 2, 2), np.uint8), table.size)
                            for _ in range(2))
    per_group.record_reactions(counts, consumes, produces)
    one_group.record_reactions(counts.sum(axis=0), consumes, produces)
    fired = counts.sum(axis=0)
    np.testing.assert_array_equal(per_group.consumed, fired @ consumes)
    np.testing.assert_array_equal(per_group.produced, fired @ produces)
    np.testing.assert_array_equal(one_group.consumed, per_group.consumed)
    with pytest.raises(ValueError, match="do not cover"):
        per_group.record_reactions(counts[:, :reactions - 1], consumes, produces)
