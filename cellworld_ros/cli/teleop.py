"""``agent teleop NAME``: drive an agent from the keyboard of a terminal.

As teleop_twist_keyboard does, a key sets a ``geometry_msgs/Twist`` that is published on the
agent's ``cmd_vel`` at a rate; here it stays in force for ``--hold`` seconds after the key (a
key held down repeats, so the agent keeps going) and then a zero Twist stops the agent, before
the node's own ``agent_cmd_timeout_s`` (0.5 s by default) would. The terminal is put in cbreak
mode (keys one at a time, no echo; Ctrl-C still interrupts) and restored on every way out:
``q``, Ctrl-C, SIGTERM, SIGHUP, an error.

:func:`keys` (bytes in, keys out) and :class:`Hold` (keys and times in, the command out) hold
the logic, without a terminal or a node, so that both are testable alone.
"""

from __future__ import annotations

import math
import os
import select
import signal
import sys
import time
from dataclasses import dataclass

from .errors import USAGE, CliError

DEFAULT_HOLD_S = 0.4
HELP = ("keys: w/s or up/down forward/back, a/d or left/right turn, space jump, x stop, "
        "e dig front, c dig below, r place front, v place below, q quit")


@dataclass(frozen=True)
class Key:
    """What one key asks for: ``drive`` (``forward`` and ``turn`` -1, 0 or 1), ``jump`` (the
    motion in force, jumping), ``stop``, ``dig`` or ``place`` (at ``target``), ``quit``."""

    action: str
    forward: int = 0
    turn: int = 0
    target: str = "front"


KEYS: dict[bytes, Key] = {
    b"w": Key("drive", forward=1), b"s": Key("drive", forward=-1),
    b"a": Key("drive", turn=1), b"d": Key("drive", turn=-1),
    b"\x1b[A": Key("drive", forward=1), b"\x1b[B": Key("drive", forward=-1),
    b"\x1b[D": Key("drive", turn=1), b"\x1b[C": Key("drive", turn=-1),
    b" ": Key("jump"), b"x": Key("stop"),
    b"e": Key("dig"), b"c": Key("dig", target="below"),
    b"r": Key("place"), b"v": Key("place", target="below"),
    b"q": Key("quit"),
}
# the arrows in the terminal's application mode (ESC O A) are the same keys
KEYS.update({b"\x1bO" + k[2:]: v for k, v in list(KEYS.items()) if k.startswith(b"\x1b[")})


def keys(data: bytes) -> tuple[list[Key], bytes]:
    """The keys in ``data`` (bytes read from a terminal), and what is left of an escape
    sequence cut off at its end (to put before the next read). Letters count in either case;
    bytes that are no key, and escape sequences that are none (F1, Ctrl-arrows), are skipped."""
    found: list[Key] = []
    i = 0
    while i < len(data):
        if data[i] != 0x1B:
            key = KEYS.get(bytes([data[i]]).lower())
            if key is not None:
                found.append(key)
            i += 1
            continue
        end = _sequence_end(data, i)
        if end is None:
            return found, data[i:]  # cut off: the rest comes with the next read
        key = KEYS.get(data[i:end])
        if key is not None:
            found.append(key)
        i = end
    return found, b""


def _sequence_end(data: bytes, i: int) -> int | None:
    """The index after the escape sequence at ``data[i]`` (ESC [ params final, ESC O final,
    or ESC and one byte), None when ``data`` ends inside it."""
    if i + 1 >= len(data):
        return None
    if data[i + 1] == ord("O"):
        return i + 3 if i + 2 < len(data) else None
    if data[i + 1] != ord("["):
        return i + 1  # a lone ESC (the Escape key): nothing
    j = i + 2
    while j < len(data) and not 0x40 <= data[j] <= 0x7E:  # parameter and intermediate bytes
        j += 1
    return j + 1 if j < len(data) else None


@dataclass(frozen=True)
class Command:
    """A velocity command: forward m/s, turn rad/s, jump."""

    forward: float = 0.0
    turn: float = 0.0
    jump: bool = False

    @property
    def moving(self) -> bool:
        return self != Command()


class Hold:
    """The command in force: the last drive key's (a jump key adds a jump to it), for
    ``hold_s`` seconds after that key; a stop, or nothing, after them."""

    def __init__(self, speed: float, turn_rate: float, hold_s: float) -> None:
        self.speed, self.turn_rate, self.hold_s = speed, turn_rate, hold_s
        self._command = Command()
        self._until = -math.inf

    def press(self, key: Key, now: float) -> None:
        if key.action == "drive":
            self._command = Command(key.forward * self.speed, key.turn * self.turn_rate)
        elif key.action == "jump":
            current = self.command(now)
            self._command = Command(current.forward, current.turn, jump=True)
        elif key.action == "stop":
            self._command, self._until = Command(), -math.inf
            return
        else:
            return
        self._until = now + self.hold_s

    def command(self, now: float) -> Command:
        return self._command if now <= self._until else Command()


def register(verbs, parent) -> None:
    teleop = verbs.add_parser("teleop", parents=[parent], help="drive an agent from the keyboard",
                              description="Drive an agent from the keyboard of this terminal. "
                              + HELP + ". A key's command holds for --hold seconds (hold the "
                              "key to keep going), then the agent stops. Needs a terminal: "
                              "without one it refuses with exit 2.")
    teleop.add_argument("name", metavar="NAME")
    teleop.add_argument("--speed", type=float, default=0.5, metavar="M_S",
                        help="forward speed, m/s (default 0.5)")
    teleop.add_argument("--turn-rate", type=float, default=1.0, metavar="RAD_S",
                        help="turn rate, rad/s (default 1.0)")
    teleop.add_argument("--hold", type=float, default=DEFAULT_HOLD_S, metavar="S",
                        help=f"seconds a key's command holds (default {DEFAULT_HOLD_S:g}, less "
                        "than the node's agent_cmd_timeout_s)")
    teleop.add_argument("--rate", type=float, default=20.0, metavar="HZ",
                        help="commands per second while one holds (default 20)")
    teleop.set_defaults(run=lambda args: _teleop(teleop, args))


def _terminate(signum, frame) -> None:
    raise KeyboardInterrupt  # the finally blocks restore the terminal and stop the agent


def _teleop(parser, args) -> int:
    import termios
    import tty

    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry

    from .agent import STOP_REPEATS, agent_topic, finite, pose_line, twist, wait_for_subscriber
    from .node_client import NodeClient

    stdin = sys.stdin.fileno()
    if not os.isatty(stdin):
        raise CliError("needs a terminal: stdin is not a tty ('cellworld agent drive' drives "
                       "without one)", code=USAGE)
    for option in ("speed", "turn_rate", "hold", "rate"):
        finite(getattr(args, option), f"--{option.replace('_', '-')}")
    if args.hold <= 0 or args.rate <= 0:
        parser.error(f"--hold and --rate must be more than 0, got {args.hold:g} and "
                     f"{args.rate:g}")
    hold, period = Hold(args.speed, args.turn_rate, args.hold), 1.0 / args.rate
    with NodeClient(args) as node:
        odometry = node.subscribe(agent_topic(node, args.name, "odom"), Odometry, qos=10)
        publisher = node.ros.create_publisher(Twist, agent_topic(node, args.name, "cmd_vel"), 10)
        wait_for_subscriber(node, publisher, args.name)
        saved = termios.tcgetattr(stdin)
        handlers = {s: signal.signal(s, _terminate) for s in (signal.SIGTERM, signal.SIGHUP)}
        shown, moving, last_sent, rest, said = None, False, -math.inf, b"", ""
        try:
            tty.setcbreak(stdin)  # keys one at a time, no echo; Ctrl-C is still SIGINT
            print(f"driving {args.name!r} on {publisher.topic_name}; {HELP}", flush=True)
            while True:
                ready, _, _ = select.select([stdin], [], [], period / 2)
                now = time.monotonic()
                if ready:
                    data = os.read(stdin, 64)
                    if not data:  # the terminal went away
                        break
                    pressed, rest = keys(rest + data)
                    if any(k.action == "quit" for k in pressed):
                        break
                    for key in pressed:
                        if key.action in ("dig", "place"):
                            said = _tool(node, args.name, key)
                        else:
                            hold.press(key, now)
                command = hold.command(now)
                if command.moving and (now - last_sent >= period or not moving):
                    publisher.publish(twist(command.forward, 0.0, command.turn, command.jump))
                    last_sent, moving = now, True
                elif moving and not command.moving:  # released: stop now, not at the timeout
                    for _ in range(STOP_REPEATS):
                        publisher.publish(twist())
                    moving = False
                line = (f"forward {command.forward:+.2f} m/s turn {command.turn:+.2f} rad/s"
                        f"{' jump' if command.jump else ''}"
                        f"{'; ' + pose_line(odometry[-1]) if odometry else ''}"
                        f"{'; ' + said if said else ''}")
                if line != shown:
                    sys.stdout.write(f"\r{line}\x1b[K")
                    sys.stdout.flush()
                    shown = line
        finally:
            termios.tcsetattr(stdin, termios.TCSADRAIN, saved)
            for sig, handler in handlers.items():
                signal.signal(sig, handler)
            for _ in range(STOP_REPEATS):
                publisher.publish(twist())
            time.sleep(0.05)  # the stop leaves before the node is closed
            print(flush=True)
    return 0


def _tool(node, name: str, key: Key) -> str:
    """A dig or place at the key's target: the node's reply or its refusal, for the status
    line (a refusal does not end the teleop)."""
    from .agent import tool_call
    try:
        reply = tool_call(node, name, key.action, target=key.target)
    except CliError as exc:
        return f"{key.action}: {exc}"
    return f"{key.action}: {' '.join(reply.split()[:3])}"
