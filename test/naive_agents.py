"""A slow, plainly written reference of the agents' rules (docs/agents.md), for the tests only.

It shares no code with the kernels: it reads the element table's plain fields (state, name),
keeps each agent as a dict and each body as a set of cells, and does one thing at a time in
Python. Fixed point as in the docs: yaw in 1/65536 turn, progress in 1/65536 cell.
"""

from __future__ import annotations

import math

ONE = 65536
ACTIONS = ("noop", "forward", "backward", "left", "right", "turn_left", "turn_right", "jump",
           "dig", "place")
COS = [round(math.cos(2 * math.pi * i / ONE) * ONE) for i in range(ONE)]
SIN = [round(math.sin(2 * math.pi * i / ONE) * ONE) for i in range(ONE)]
WALL = "wall"


class Reference:
    """The agents of one grid (a numpy array it changes in place)."""

    def __init__(self, grid, table, agents: list[dict]) -> None:
        self.grid = grid
        self.state = {e.id: e.state for e in table.elements}
        self.agent_id = table.id_of("agent")
        self.wall_id = table.wall
        self.agents = sorted(agents, key=lambda a: a["name"])

    # -- cells -------------------------------------------------------------------------------
    def inside(self, c) -> bool:
        return all(0 <= c[i] < self.grid.shape[i] for i in range(3))

    def element(self, c) -> int:
        return int(self.grid[c]) if self.inside(c) else self.wall_id

    def free(self, c) -> bool:
        return self.inside(c) and self.state[int(self.grid[c])] != "solid"

    def solid(self, c) -> bool:
        return self.inside(c) and self.state[int(self.grid[c])] == "solid"

    @staticmethod
    def body(agent, shift=(0, 0, 0)) -> list[tuple[int, int, int]]:
        (x, y, z), (w, d, h) = agent["lo"], agent["size"]
        return [(i + shift[0], j + shift[1], k + shift[2]) for i in range(x, x + w)
                for j in range(y, y + d) for k in range(z, z + h)]

    # -- motion ------------------------------------------------------------------------------
    def move(self, agent, shift) -> None:
        """The body moves by ``shift``; what the entered cells held goes, in x, y, z order,
        into the cells it left, in the same order."""
        old, new = self.body(agent), self.body(agent, shift)
        entered = sorted(set(new) - set(old))
        left = sorted(set(old) - set(new))
        contents = [int(self.grid[c]) for c in entered]
        for c in entered:
            self.grid[c] = self.agent_id
        for c, e in zip(left, contents):
            self.grid[c] = e
        agent["lo"] = [agent["lo"][i] + shift[i] for i in range(3)]
        agent["moved"] = [agent["moved"][i] + shift[i] for i in range(3)]

    def blocker(self, agent, shift):
        old = set(self.body(agent))
        for c in self.body(agent, shift):
            if c not in old and not self.free(c):
                return c
        return None

    def step_once(self, agent, dx, dy) -> bool:
        """One cell on x or y; a step-up when only the bottom layer is blocked, by solids, and
        the cells one higher are free."""
        blocked = self.blocker(agent, (dx, dy, 0))
        if blocked is None:
            self.move(agent, (dx, dy, 0))
            return True
        old = set(self.body(agent))
        z0, h = agent["lo"][2], agent["size"][2]
        entered_bottom = [c for c in self.body(agent, (dx, dy, 0)) if c not in old and c[2] == z0]
        only_solids = all(self.free(c) or self.solid(c) for c in entered_bottom)
        above = [(i, j, z0 + h) for (i, j, k) in self.body(agent) if k == z0]
        if only_solids and all(self.free(c) for c in above) \
                and self.blocker(agent, (dx, dy, 1)) is None:
            self.move(agent, (dx, dy, 1))
            return True
        agent["blocked"] = (self.element(blocked), blocked)
        return False

    def supported(self, agent) -> bool:
        x, y, z = agent["lo"]
        if z == 0:
            return True
        w, d, _ = agent["size"]
        return any(self.solid((i, j, z - 1)) for i in range(x, x + w) for j in range(y, y + d))

    @staticmethod
    def front(yaw: int) -> int:
        """The nearest axis direction as a quarter turn; an exact diagonal takes x."""
        best = None
        for q in range(4):
            away = abs((yaw - q * ONE // 4 + ONE // 2) % ONE - ONE // 2)
            key = (away, q % 2)  # nearer first, then the x axes (q even)
            if best is None or key < best[0]:
                best = (key, q)
        return best[1]

    # -- tools -------------------------------------------------------------------------------
    @staticmethod
    def distance(agent, c) -> int:
        lo, size = agent["lo"], agent["size"]
        return max(max(lo[i] - c[i], 0, c[i] - (lo[i] + size[i] - 1)) for i in range(3))

    def front_cells(self, agent, reach=1):
        dx, dy = ((1, 0), (0, 1), (-1, 0), (0, -1))[self.front(agent["yaw"])]
        old = set(self.body(agent))
        cells = set()
        for c in old:
            for r in range(1, reach + 1):
                t = (c[0] + r * dx, c[1] + r * dy, c[2])
                if t not in old and self.inside(t):
                    cells.add(t)
        return sorted(cells)

    def dig(self, agent, cells, count) -> int:
        order = sorted(cells, key=lambda c: (self.distance(agent, c), -c[2], c[1], c[0]))
        room = agent["capacity"] - sum(agent["carried"].values())
        taken = 0
        for c in order:
            if taken >= min(count, room):
                break
            e = int(self.grid[c])
            if e in (0, self.agent_id):
                continue
            self.grid[c] = 0
            agent["carried"][e] = agent["carried"].get(e, 0) + 1
            taken += 1
        return taken

    def place(self, agent, cells, element, count) -> int:
        order = sorted(cells, key=lambda c: (c[2], self.distance(agent, c), c[1], c[0]))
        put = 0
        for c in order:
            if put >= min(count, agent["carried"].get(element, 0)):
                break
            if self.grid[c] != 0:
                continue
            self.grid[c] = element
            agent["carried"][element] -= 1
            put += 1
        if agent["carried"].get(element) == 0:
            del agent["carried"][element]
        return put

    # -- a step ------------------------------------------------------------------------------
    def step(self) -> None:
        for agent in self.agents:
            self.turn(agent)

    def turn(self, agent) -> None:
        action = ACTIONS[agent.pop("action", 0)]
        agent["blocked"], agent["moved"] = None, [0, 0, 0]
        forward, lateral, rate, jump = agent["command"]
        agent["yaw"] = (agent["yaw"] + rate + {"turn_left": ONE // 4,
                                               "turn_right": -ONE // 4}.get(action, 0)) % ONE
        if forward or lateral:
            c, s = COS[agent["yaw"]], SIN[agent["yaw"]]
            limit = 2 * ONE - 1
            agent["px"] = max(-limit, min(limit, agent["px"] + (forward * c - lateral * s) // ONE))
            agent["py"] = max(-limit, min(limit, agent["py"] + (forward * s + lateral * c) // ONE))
        for key, unit in (("px", (1, 0)), ("py", (0, 1))):
            if abs(agent[key]) >= ONE:
                sign = 1 if agent[key] > 0 else -1
                if self.step_once(agent, sign * unit[0], sign * unit[1]):
                    agent[key] -= sign * ONE
                else:
                    agent[key] = 0
        if action in ("forward", "backward", "left", "right"):
            quarter = self.front(agent["yaw"]) + {"forward": 0, "backward": 2, "left": 1,
                                                  "right": 3}[action]
            self.step_once(agent, *((1, 0), (0, 1), (-1, 0), (0, -1))[quarter % 4])
        elif action == "dig":
            self.dig(agent, self.front_cells(agent), 1)
        elif action == "place" and agent["carried"]:
            most = max(agent["carried"].values())
            element = min(e for e, n in agent["carried"].items() if n == most)
            self.place(agent, self.front_cells(agent), element, 1)
        jumped = False
        if action == "jump" or jump:
            top = [(i, j, k + 1) for (i, j, k) in self.body(agent)
                   if k == agent["lo"][2] + agent["size"][2] - 1]
            if self.supported(agent) and all(self.free(c) for c in top):
                self.move(agent, (0, 0, 1))
                jumped = True
        if not jumped and not self.supported(agent):
            self.move(agent, (0, 0, -1))
