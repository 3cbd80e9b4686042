"""Scripted policies for the learning tasks: each reads only its observation (the ``voxels``
cube around the agent and its ``state``), never the world, and returns an action code.

The voxels are egocentric: index ``[c + f, c + l, c + u]`` (``c = k // 2``) is the cell ``f``
ahead, ``l`` to the left and ``u`` up from the body's lowest cell. A policy keeps a little
memory (the last position, to notice a blocked move) and is made fresh per episode.
"""

from __future__ import annotations

import math

import numpy as np

from cellworld_ros.core import ACTIONS

#: What near() returns when the neighbour is the one in front (the caller digs or places).
IN_FRONT = -1
NOOP, FORWARD, BACKWARD, LEFT, RIGHT, TURN_LEFT, TURN_RIGHT, JUMP, DIG, PLACE = range(len(ACTIONS))
VACUUM, STONE, SAND, WATER, LAVA, STEAM = range(6)
#: What a body may enter (vacuum, liquids, gases).
FREE = (VACUUM, WATER, LAVA, STEAM)
#: Unit moves on the ground plane in the agent's frame (forward, left) -> the action making it.
MOVES = {(1, 0): FORWARD, (-1, 0): BACKWARD, (0, 1): LEFT, (0, -1): RIGHT}
#: The turn that brings a neighbour (forward, left) in front (behind: two left turns).
TURNS = {(0, 1): TURN_LEFT, (0, -1): TURN_RIGHT, (-1, 0): TURN_LEFT}


def front_of(yaw: float) -> tuple[int, int]:
    """The axis direction (x, y) nearest to ``yaw``."""
    quarter = round(yaw / (math.pi / 2)) % 4
    return ((1, 0), (0, 1), (-1, 0), (0, -1))[quarter]


def to_agent(d, front) -> tuple[int, int]:
    """A world offset (dx, dy) in the agent's frame (forward, left)."""
    fx, fy = front
    return (d[0] * fx + d[1] * fy, -d[0] * fy + d[1] * fx)


def to_world(fl, front) -> tuple[int, int]:
    fx, fy = front
    return (fl[0] * fx - fl[1] * fy, fl[0] * fy + fl[1] * fx)


class Policy:
    """The moves every task's policy shares."""

    def __init__(self, seed: int = 0) -> None:
        self.rng = np.random.default_rng(seed)
        self.last = None
        self.moving = False
        self.stuck = 0

    def __call__(self, obs) -> int:
        self.v = obs["voxels"]
        self.c = self.v.shape[0] // 2
        state = obs["state"]
        self.pos = tuple(int(p) for p in state["position"])
        self.front = front_of(float(state["yaw"][0]))
        self.carried = state["carried"]
        # a move that left the body where it was (turns, digs and places count for nothing)
        if self.moving:
            self.stuck = self.stuck + 1 if self.pos == self.last else 0
        self.last = self.pos
        action = self.act(state)
        self.moving = action in MOVES.values()
        return action

    def act(self, state) -> int:
        raise NotImplementedError

    def cell(self, f: int, l: int, u: int) -> int:
        c = self.c
        return int(self.v[c + f, c + l, c + u])

    def near(self, test) -> int | None:
        """The action that digs or places at a neighbour for which ``test(f, l)`` holds (in
        front), or turns to one; None if no neighbour does."""
        if test(1, 0):
            return IN_FRONT
        for fl, turn in TURNS.items():
            if test(*fl):
                return turn
        return None

    def nearest(self, ids, ups) -> tuple[int, int] | None:
        """The (forward, left) offset of the nearest cell holding one of ``ids`` at one of the
        heights ``ups`` (ground-plane distance), or None if none is in view."""
        c = self.c
        found = None
        for u in ups:
            layer = np.isin(self.v[:, :, c + u], ids)
            fs, ls = np.nonzero(layer)
            if fs.size:
                d = np.abs(fs - c) + np.abs(ls - c)
                i = int(np.argmin(d))
                if found is None or d[i] < found[0]:
                    found = (int(d[i]), (int(fs[i] - c), int(ls[i] - c)))
        return None if found is None else found[1]

    def toward(self, fl) -> int:
        """One move toward the ground-plane offset ``fl`` (forward, left); when the last move
        did not move the body, a jump (to climb) or a turn."""
        if self.stuck >= 2:  # blocked twice: jump (a step-up follows), or try another way
            self.stuck = 0
            return JUMP if self.rng.integers(2) else int(self.rng.choice(list(MOVES.values())))
        f, l = fl
        if f == 0 and l == 0:
            return NOOP
        if abs(f) >= abs(l):
            return FORWARD if f > 0 else BACKWARD
        return LEFT if l > 0 else RIGHT

    def toward_world(self, target) -> int:
        return self.toward(to_agent((target[0] - self.pos[0], target[1] - self.pos[1]),
                                    self.front))

    def face(self, direction) -> int | None:
        """The turn toward the world direction ``direction``; None when already facing it."""
        fl = to_agent(direction, self.front)
        return None if fl == (1, 0) else TURNS[fl]

    def wander(self) -> int:
        if self.stuck or self.cell(1, 0, 0) not in FREE or self.cell(1, 0, 1) not in FREE:
            return int(self.rng.choice((TURN_LEFT, TURN_RIGHT)))
        return FORWARD


class DigPolicy(Policy):
    """Walk to the nearest sand, face it and dig."""

    def act(self, state) -> int:
        def sand_at(f, l):
            return self.cell(f, l, 0) == SAND or self.cell(f, l, 1) == SAND
        action = self.near(sand_at)
        if action == IN_FRONT:
            return DIG
        if action is not None:
            return action
        target = self.nearest([SAND], (0, 1))
        return self.wander() if target is None else self.toward(target)


class QuenchPolicy(Policy):
    """Walk into the pond and dig water until carrying ``LOAD``, then climb the basin's rim
    and place the water over the lava, until it is all placed."""

    LOAD = 6

    def __init__(self, seed: int = 0) -> None:
        super().__init__(seed)
        self.loaded = False

    def act(self, state) -> int:
        water = int(self.carried[WATER])
        if water >= self.LOAD:
            self.loaded = True
        elif water == 0:
            self.loaded = False
        if not self.loaded:
            action = self.near(lambda f, l: WATER in (self.cell(f, l, 0), self.cell(f, l, 1)))
            if action == IN_FRONT:
                return DIG
            if action is not None:
                return action
            target = self.nearest([WATER], (-1, 0, 1))
            return self.wander() if target is None else self.toward(target)

        def over_lava(f, l):
            return (self.cell(f, l, 0) == VACUUM and self.cell(f, l, 1) == VACUUM
                    and any(self.cell(f, l, u) == LAVA for u in (-1, -2, -3)))
        action = self.near(over_lava)
        if action == IN_FRONT:
            return PLACE
        if action is not None:
            return action
        target = self.nearest([LAVA], (-3, -2, -1, 0))
        return self.wander() if target is None else self.toward(target)


class TunnelPolicy(Policy):
    """Line up with the goal's middle row on y, then face +x and go, digging whatever
    solid stands in front."""

    def act(self, state) -> int:
        goal = state["goal"]
        ty = (int(goal[1]) + int(goal[4])) // 2
        if self.pos[1] != ty and self.stuck < 2:
            return self.toward_world((self.pos[0], ty))
        turn = self.face((1, 0))
        if turn is not None:
            return turn
        if self.cell(1, 0, 0) not in FREE or self.cell(1, 0, 1) not in FREE:
            return DIG
        return FORWARD


class BuildPolicy(Policy):
    """Dig stone from an outcrop until carrying enough for the goal strip, then stand west of
    each goal column in turn, face +x and place until it is full."""

    def __init__(self, seed: int = 0) -> None:
        super().__init__(seed)
        self.building = False

    def act(self, state) -> int:
        goal = state["goal"]
        (gx, gy0, gz), gy1, height = (int(g) for g in goal[:3]), int(goal[4]), \
            int(goal[5]) - int(goal[2]) + 1
        columns = gy1 - gy0 + 1
        stone = int(self.carried[STONE])
        if stone >= columns * height:
            self.building = True
        elif stone == 0:
            self.building = False
        if not self.building:
            def outcrop(f, l):
                x, y = np.add(self.pos[:2], to_world((f, l), self.front))
                in_goal = x == gx and gy0 <= y <= gy1
                return not in_goal and STONE in (self.cell(f, l, 0), self.cell(f, l, 1))
            action = self.near(outcrop)
            if action == IN_FRONT:
                return DIG
            if action is not None:
                return action
            target = self.nearest([STONE], (0, 1))
            return self.wander() if target is None else self.toward(target)
        for y in range(gy0, gy1 + 1):
            stand = (gx - 1, y)
            ahead = to_agent((gx - self.pos[0], y - self.pos[1]), self.front)
            c = self.c
            if max(abs(ahead[0]), abs(ahead[1])) > c:
                full = False  # out of view: go and look
            else:
                full = all(self.cell(ahead[0], ahead[1], gz - self.pos[2] + k) == STONE
                           for k in range(height))
            if full:
                continue
            if self.pos[:2] != stand:
                return self.toward_world(stand)
            turn = self.face((1, 0))
            return PLACE if turn is None else turn
        return NOOP
