"""The four tasks (docs/envs.md): each lays out its world from ``self.np_random`` and scores it.

Every world is 32 x 32 x 16 cells on a stone floor two cells thick (ground level z = 2), and
everything an agent needs lies within 7 cells of where it starts, inside its default ``voxels``
view. With several agents (the parallel API) the matter is shared: the scores of Quench and
Build are the team's, those of Dig and Tunnel each agent's own.
"""

from __future__ import annotations

import numpy as np

from .base import CellworldEnv, Layout
from ..core.kernels.agents import X, Z
from .terrain import FLOOR, batch_column_heights, column_heights, fill, floor, mound, pit, ring


class DigEnv(CellworldEnv):
    """Gather sand from mounds on a stone plain: reward per sand cell carried (net: placing it
    back costs as much). Success: the agents carry ``SAND_PER_AGENT`` cells each on average."""

    task = "Dig"
    time_limit = 120
    SAND_PER_AGENT = 20
    MOUND_RADIUS = 3.0
    MOUND_HEIGHT = 3

    def _generate(self) -> Layout:
        stone, sand = self.table.id_of("stone"), self.table.id_of("sand")
        grid = floor(self.world_shape, stone)
        nx, ny, _ = self.world_shape
        centres = [self._rand_cell((6, 6), (nx - 7, ny - 7)) for _ in range(1 + self.n_agents)]
        for centre in centres:
            mound(grid, centre, self.MOUND_RADIUS, self.MOUND_HEIGHT, sand)
        starts = self._starts(grid, (1, 1), (nx - 2, ny - 2), centres,
                              self.MOUND_RADIUS + 1.5, self.MOUND_RADIUS + 4.0)
        return Layout(grid, starts)

    def _scores(self) -> np.ndarray:
        agents, sand = self.sim.world.agents, self.table.id_of("sand")
        return np.array([agents.carried[agents.index(n), sand] for n in self.names], float)

    def _is_success(self, scores: np.ndarray) -> bool:
        return bool(scores.sum() >= self.SAND_PER_AGENT * self.n_agents)

    def _batch_scores(self, envs, batch, goals, previous) -> np.ndarray:
        return batch.carried[:, 0, self.table.id_of("sand")].astype(np.float64)

    def _batch_success(self, scores: np.ndarray) -> np.ndarray:
        return scores >= self.SAND_PER_AGENT


class QuenchEnv(CellworldEnv):
    """Lava lies in a basin sunk one cell into the ground behind a one-cell stone rim; water
    lies in a pond sunk into the ground some cells away. Neither can flow to the other: the
    agents must carry water (dig it from the pond, place it over the rim). Reward: the stone
    the lava-water reaction produced, from the ledger's ``produced`` counts (the team's).
    Success: ``STONE`` cells produced."""

    task = "Quench"
    time_limit = 150
    STONE = 8
    BASIN = 4  # interior of the basin and of the pond, cells on a side

    def _generate(self) -> Layout:
        stone = self.table.id_of("stone")
        grid = floor(self.world_shape, stone)
        nx, ny, _ = self.world_shape
        b = self.BASIN
        # the pond's corner 9 to 10 cells from the basin's along one axis, a little off on the other
        basin = self._rand_cell((8, 8), (nx - 8 - b, ny - 8 - b))
        along = int(self.np_random.integers(2))
        gap = int(self.np_random.integers(9, 11)) * (1 if self.np_random.integers(2) else -1)
        side = int(self.np_random.integers(-2, 3))
        pond = [basin[0] + side, basin[1] + side]
        pond[along] = basin[along] + gap
        pond = tuple(int(np.clip(p, 2, n - 2 - b)) for p, n in zip(pond, (nx, ny)))
        pit(grid, basin, (basin[0] + b - 1, basin[1] + b - 1), self.table.id_of("lava"))
        ring(grid, basin, (basin[0] + b - 1, basin[1] + b - 1), stone)
        pit(grid, pond, (pond[0] + b - 1, pond[1] + b - 1), self.table.id_of("water"))
        pond_centre = (pond[0] + (b - 1) / 2, pond[1] + (b - 1) / 2)
        starts = self._starts(grid, (1, 1), (nx - 2, ny - 2), [pond_centre], b / 2 + 1.5,
                              b / 2 + 4.0)
        return Layout(grid, starts)

    def _scores(self) -> np.ndarray:
        produced = int(self.sim.world.ledger.produced[self.table.id_of("stone")])
        return np.full(self.n_agents, float(produced))

    def _is_success(self, scores: np.ndarray) -> bool:
        return bool(scores[0] >= self.STONE)

    def _batch_scores(self, envs, batch, goals, previous) -> np.ndarray:
        # each world's ledger.produced is a view of the batch's row (Batch.adopt)
        return batch.produced[:, self.table.id_of("stone")].astype(np.float64)

    def _batch_success(self, scores: np.ndarray) -> np.ndarray:
        return scores >= self.STONE


class TunnelEnv(CellworldEnv):
    """A stone barrier 3 or 4 cells high (a body climbs 2: a jump, then a step-up) and 1 or 2
    thick runs across the whole width of the world; the goal, a 3 x 3 patch of ground, lies
    behind it (its cells are ``state["goal"]``). Reward 1 on an agent's first arrival (its
    lowest cell in the goal box). Success: every agent arrived."""

    task = "Tunnel"
    time_limit = 100
    has_goal = True

    def _generate(self) -> Layout:
        stone = self.table.id_of("stone")
        grid = floor(self.world_shape, stone)
        nx, ny, _ = self.world_shape
        bx = int(self.np_random.integers(12, 17))
        thick = int(self.np_random.integers(1, 3))
        high = int(self.np_random.integers(3, 5))
        fill(grid, (bx, 0, FLOOR), (bx + thick - 1, ny - 1, FLOOR + high - 1), stone)
        starts = self._starts(grid, (bx - 6, 3), (bx - 2, ny - 4))
        # the goal within reach of the view: beyond the barrier, near the first agent's row
        gx = bx + thick + int(self.np_random.integers(1, 4))
        gy = int(np.clip(starts[0][1] + self.np_random.integers(-3, 2), 1, ny - 4))
        goal = ((gx, gy, FLOOR), (gx + 2, gy + 2, FLOOR + 2))
        return Layout(grid, starts, goal)

    def _scores(self) -> np.ndarray:
        # 1 from an agent's first arrival on: the last scores (zero at the reset) say who has
        lo, hi = np.array(self.goal[0]), np.array(self.goal[1])
        agents = self.sim.world.agents
        cells = agents.ints[[agents.index(name) for name in self.names], X:Z + 1]
        inside = ((cells >= lo) & (cells <= hi)).all(axis=1)
        return np.maximum(self._score, inside.astype(float))

    def _is_success(self, scores: np.ndarray) -> bool:
        return bool((scores >= 1).all())

    def _batch_scores(self, envs, batch, goals, previous) -> np.ndarray:
        cells = batch.ints[:, 0, X:Z + 1]
        inside = ((cells >= goals[:, 0]) & (cells <= goals[:, 1])).all(axis=1)
        return np.maximum(previous, inside.astype(np.float64))

    def _batch_success(self, scores: np.ndarray) -> np.ndarray:
        return scores >= 1


class BuildEnv(CellworldEnv):
    """Raise matter on a goal strip of 3 columns (``state["goal"]``, empty at the start) to a
    height of 2 cells; stone lies in 2 x 2 x 3 outcrops nearby (stone does not slide, so it
    stacks). Reward: per cell of new height (solid cells, not bodies, counted from the ground
    up in each goal column, up to 2; the team's). Success: every goal column 2 high."""

    task = "Build"
    time_limit = 150
    has_goal = True
    HEIGHT = 2
    LENGTH = 3

    def _generate(self) -> Layout:
        stone = self.table.id_of("stone")
        grid = floor(self.world_shape, stone)
        nx, ny, _ = self.world_shape
        gx, gy = self._rand_cell((14, 9), (nx - 6, ny - 12))
        goal = ((gx, gy, FLOOR), (gx, gy + self.LENGTH - 1, FLOOR + self.HEIGHT - 1))
        outcrops = []
        for _ in range(1 + self.n_agents // 2):
            ox = gx - int(self.np_random.integers(4, 8))
            oy = gy + (int(self.np_random.integers(-6, -3)) if self.np_random.integers(2)
                       else int(self.np_random.integers(self.LENGTH + 2, self.LENGTH + 5)))
            fill(grid, (ox, oy, FLOOR), (ox + 1, oy + 1, FLOOR + 2), stone)
            outcrops.append((ox + 0.5, oy + 0.5))
        # starts west of the strip, off the outcrops, the first outcrop in view
        starts = self._starts(grid, (gx - 7, gy - 4), (gx - 2, gy + self.LENGTH + 3),
                              outcrops[:1], 2.0, 6.0)
        return Layout(grid, starts, goal)

    def _scores(self) -> np.ndarray:
        (x0, y0, _), (x1, y1, _) = self.goal
        heights = column_heights(self.sim.world.grid, (x0, y0), (x1, y1), self._solid, self.HEIGHT)
        return np.full(self.n_agents, float(heights.sum()))

    def _is_success(self, scores: np.ndarray) -> bool:
        return bool(scores[0] >= self.HEIGHT * self.LENGTH)

    def _batch_scores(self, envs, batch, goals, previous) -> np.ndarray:
        heights = batch_column_heights(batch.grids, goals[:, 0, :2], goals[:, 1, :2],
                                       self._solid, self.HEIGHT)
        return heights.sum(axis=(1, 2)).astype(np.float64)

    def _batch_success(self, scores: np.ndarray) -> np.ndarray:
        return scores >= self.HEIGHT * self.LENGTH


TASKS: dict[str, type[CellworldEnv]] = {
    "Dig": DigEnv, "Quench": QuenchEnv, "Tunnel": TunnelEnv, "Build": BuildEnv}
