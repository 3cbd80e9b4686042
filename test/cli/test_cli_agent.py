"""``cellworld agent ...`` against a live, stepping node in another process: each verb's reply
and exit 0, exit 1 with the reason on a refusal or an agent the node does not have, exit 2 on a
usage error; ``teleop`` driven through a pseudo-terminal (keys in, the agent moves, the
terminal restored on q, Ctrl-C and SIGTERM); its key handling alone (bytes in, keys out)."""

from __future__ import annotations

import fcntl
import os
import signal
import subprocess
import termios
import time
from concurrent.futures import ThreadPoolExecutor

import pytest
import yaml
from nav_msgs.msg import Odometry
from std_msgs.msg import String

from cellworld_ros.cli.teleop import Command, Hold, Key, keys
from cellworld_ros.client import Client

from cli_helpers import CELLWORLD, cellworld, start_node

WAIT = "--timeout=20"  # for a success under load: discovery and the reply
SHORT = "--timeout=3"  # for a usage error or no node
LACKING = "--timeout=8"  # for an agent that is not there (the node itself is found under load)


@pytest.fixture(scope="module")
def node(tmp_path_factory):
    # stepping, with one agent from the parameters in the corner of an empty 16 x 16 x 12 box
    with start_node(tmp_path_factory.mktemp("worlds"), start_paused=False,
                    world_size=[16, 16, 12], agents=["walker"],
                    **{"agents.walker.position": [0.25, 0.25, 0.0]}) as process:
        # a node still compiling its other kernels (cold cache: minutes here) answers late
        deadline = time.time() + 600
        while "other kernels loaded" not in process.output() and time.time() < deadline:
            time.sleep(0.2)
        yield process


@pytest.fixture(scope="module")
def client(node):
    with Client("cli_agent_test") as c:
        yield c


def ok(*args: str) -> str:
    result = cellworld(*args)
    assert result.returncode == 0, (args, result.stdout, result.stderr)
    return result.stdout


def failed(*args: str, code: int = 1, reason: str) -> None:
    result = cellworld(*args)
    assert result.returncode == code, (args, result.stdout, result.stderr)
    assert reason in result.stderr, (args, result.stderr)
    assert result.stdout == ""


def state(client, name: str, where=lambda d: True, timeout: float = 20.0) -> dict:
    received = client.collect(f"/cellworld/agents/{name}/state", String)
    try:
        msg = client.wait_for(received, where=lambda m: where(yaml.safe_load(m.data)),
                              timeout=timeout)
    finally:
        client.stop_collecting(received)
    return yaml.safe_load(msg.data)


# -- the key handling alone ------------------------------------------------------------------
def test_keys_are_read_from_bytes_arrows_and_letters_alike():
    found, rest = keys(b"wW\x1b[A\x1bOBad\x1b[D\x1b[C excrvq")
    assert [(k.action, k.forward, k.turn) for k in found[:8]] == [
        ("drive", 1, 0), ("drive", 1, 0), ("drive", 1, 0), ("drive", -1, 0),
        ("drive", 0, 1), ("drive", 0, -1), ("drive", 0, 1), ("drive", 0, -1)]
    assert [(k.action, k.target) for k in found[8:]] == [
        ("jump", "front"), ("dig", "front"), ("stop", "front"), ("dig", "below"),
        ("place", "front"), ("place", "below"), ("quit", "front")]
    assert rest == b""


def test_keys_skip_other_sequences_and_keep_a_cut_off_one():
    # Ctrl-up (ESC [ 1 ; 5 A) and F1 (ESC O P) are no keys: their A and P are not 'a' and 'p'
    found, rest = keys(b"\x1b[1;5A\x1bOPz\x1b")
    assert found == [] and rest == b"\x1b"
    found, rest = keys(rest + b"[")
    assert found == [] and rest == b"\x1b["
    found, rest = keys(rest + b"Aq")
    assert [k.action for k in found] == ["drive", "quit"] and found[0].forward == 1
    assert rest == b""


def test_a_key_holds_its_command_then_stops():
    hold = Hold(speed=0.5, turn_rate=1.0, hold_s=0.4)
    assert hold.command(0.0) == Command()
    hold.press(Key("drive", forward=1), 10.0)
    assert hold.command(10.3) == Command(0.5, 0.0)
    hold.press(Key("jump"), 10.3)  # keeps the motion, jumping, and holds again
    assert hold.command(10.6) == Command(0.5, 0.0, jump=True)
    assert hold.command(10.71) == Command()  # released: a stop
    hold.press(Key("drive", turn=-1), 11.0)
    assert hold.command(11.1) == Command(0.0, -1.0)
    hold.press(Key("stop"), 11.2)
    assert not hold.command(11.2).moving


# -- the verbs -------------------------------------------------------------------------------
def test_spawn_list_state_remove(node, client):
    out = ok("agent", "spawn", "bob", "--position", "1.05", "1.05", "0", "--yaw", "1.5708",
             "--capacity", "5", WAIT)
    assert out.startswith("spawned 'bob' cells=10,10,0..10,10,1"), out
    failed("agent", "spawn", "bob", "--position", "1.05", "1.05", "0", WAIT,
           reason="refused: an agent named 'bob' exists already")
    failed("agent", "spawn", "wall", "--position", "-1", "0", "0", WAIT, reason="refused:")
    lines = ok("agent", "list", WAIT).splitlines()
    assert "bob cells=10,10,0..10,10,1 carried=0" in lines, lines
    assert any(line.startswith("walker cells=") for line in lines), lines
    document = yaml.safe_load(ok("agent", "state", "bob", WAIT))
    assert document["name"] == "bob" and document["capacity"] == 5
    assert document["front"] == [0, 1]  # yaw a quarter turn: +y
    assert ok("agent", "remove", "bob", WAIT).startswith("dug=0 placed=0 carried=0")
    failed("agent", "remove", "bob", WAIT, reason="refused: no agent named 'bob'")
    assert not any(line.startswith("bob ") for line in ok("agent", "list", WAIT).splitlines())


def test_drive_moves_the_agent_then_stops_it(node, client):
    before = state(client, "walker")
    out = ok("agent", "drive", "walker", "--forward", "0.5", "--turn", "0.2", "--for", "1.5",
             WAIT)
    assert out.startswith("drove 'walker' 1.5 s at 20 Hz ("), out
    assert "then stopped; base_link" in out, out
    after = state(client, "walker", where=lambda d: d["command"]["forward"] == 0.0
                  and d["cells"] != before["cells"])
    assert after["yaw"] != before["yaw"]
    assert after["command"] == {"forward": 0.0, "lateral": 0.0, "turn": 0.0, "jump": False}


def test_dig_and_place(node, client):
    ok("agent", "spawn", "digger", "--position", "0.85", "1.25", "0", WAIT)  # cell 8,12; yaw +x
    try:
        # a flat layer of sand before it (a column would topple), two of it within reach 2
        layer = [str(v) for i in (9, 10, 11) for j in (11, 12, 13) for v in (i, j, 0)]
        ok("spawn", "sand", "--cells", *layer, WAIT)
        out = ok("agent", "dig", "digger", "--count", "2", "--reach", "2", WAIT)
        assert out.startswith("dug=2 placed=0 carried=2 sand=2"), out
        assert state(client, "digger", where=lambda d: d["carried"])["carried"] == {"sand": 2}
        failed("agent", "place", "digger", "--element", "water", WAIT,
               reason="refused: agent 'digger' carries no water")
        # back where the first came from (lowest first), then on top of it
        out = ok("agent", "place", "digger", "--target", "front", WAIT)
        assert out.startswith("dug=0 placed=1 carried=1 sand=1"), out
        out = ok("agent", "place", "digger", "--cells", "9", "12", "1", WAIT)
        assert out.startswith("dug=0 placed=1 carried=0"), out
    finally:
        cellworld("agent", "remove", "digger", WAIT)


REFUSALS = [  # each waits out its timeout: the node must be found within it
    (["drive", "nobody", "--for", "0.1", LACKING], 1, "has no agent 'nobody' (no topic "
     "/cellworld/agents/nobody/cmd_vel"),
    (["dig", "nobody", LACKING], 1,
     "has no agent 'nobody' (no service /cellworld/agents/nobody/dig"),
    (["place", "nobody", LACKING], 1,
     "has no agent 'nobody' (no service /cellworld/agents/nobody/place"),
    (["state", "nobody", LACKING], 1,
     "has no agent 'nobody' (no topic /cellworld/agents/nobody/state"),
    (["list", "--node", "/nobody_here", SHORT], 1,
     "cellworld agent list: no node /nobody_here in reach after 3 s"),
]


def test_an_agent_the_node_lacks_and_no_node_exit_1(node):
    """Each waits out its timeout, so they run at once."""
    def run(case):
        return case, cellworld("agent", *case[0])
    with ThreadPoolExecutor(len(REFUSALS)) as pool:
        for (args, code, reason), result in pool.map(run, REFUSALS):
            assert result.returncode == code, (args, result.stdout, result.stderr)
            assert reason in result.stderr, (args, result.stderr)
            assert result.stdout == ""


@pytest.mark.parametrize(("args", "reason"), [
    (["drive", "walker", "--forward", "nan"], "--forward must be a finite number, got nan"),
    (["drive", "walker", "--rate", "0"], "--rate must be more than 0 per second, got 0"),
    (["drive", "walker", "--for", "-1"], "--for must be 0 or more seconds, got -1"),
    (["spawn", "bob", "--position", "1", "inf", "0"], "--position (Y) must be a finite number"),
    (["spawn", "bob"], "the following arguments are required: --position"),
    (["dig", "walker", "--target", "below", "--box", "0", "0", "0", "1", "1", "1"],
     "--target below and a region (--box) exclude each other"),
    (["place", "walker", "--cells", "1", "2"], "--cells takes triples"),
    (["teleop", "walker"], "cellworld agent teleop: needs a terminal: stdin is not a tty"),
])
def test_a_usage_error_exits_2(args, reason):
    result = cellworld("agent", *args, SHORT, stdin=subprocess.DEVNULL)
    assert result.returncode == 2, (args, result.stdout, result.stderr)
    assert reason in result.stderr, result.stderr


# -- teleop through a pseudo-terminal --------------------------------------------------------
class Teleop:
    """``cellworld agent teleop`` with a pseudo-terminal as its controlling terminal and stdin
    (so that the terminal's Ctrl-C is its SIGINT), its output in a file."""

    def __init__(self, name: str, log) -> None:
        self.name = name
        self.master, self.slave = os.openpty()
        self.before = termios.tcgetattr(self.slave)
        self.log = log
        slave = self.slave

        def controlling_terminal() -> None:  # in the child, after setsid
            fcntl.ioctl(slave, termios.TIOCSCTTY, 0)

        self.proc = subprocess.Popen(  # noqa: PLW1509 (the child only takes the terminal)
            [str(CELLWORLD), "agent", "teleop", name, "--hold", "0.3", WAIT], stdin=slave,
            stdout=log.open("w"), stderr=subprocess.STDOUT, start_new_session=True,
            preexec_fn=controlling_terminal)

    def output(self) -> str:
        return self.log.read_text()

    def wait_until_driving(self, timeout: float = 60.0) -> None:
        deadline = time.time() + timeout
        while f"driving {self.name!r}" not in self.output():
            assert self.proc.poll() is None, self.output()
            assert time.time() < deadline, self.output()
            time.sleep(0.05)

    def press(self, data: bytes, times: int = 1, every: float = 0.1) -> None:
        for _ in range(times):
            os.write(self.master, data)
            time.sleep(every)

    def attributes(self) -> list:
        return termios.tcgetattr(self.slave)

    def finish(self, timeout: float = 20.0) -> int:
        try:
            return self.proc.wait(timeout)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
                self.proc.wait()
            os.close(self.master)
            os.close(self.slave)


def test_teleop_drives_with_keys_and_q_restores_the_terminal(node, client, tmp_path):
    # its own agent in the middle of the box, facing +y: room to drive whatever walker did
    reply = client.edit("/cellworld/spawn_agent", name="pilot", position=[0.85, 0.45, 0.0],
                        yaw=1.5708)
    assert reply.successful, reply.reason
    odometry = client.collect("/cellworld/agents/pilot/odom", Odometry, qos=10)
    teleop = Teleop("pilot", tmp_path / "teleop.log")
    try:
        teleop.wait_until_driving()
        assert not teleop.attributes()[3] & termios.ECHO  # cbreak: no echo while it runs
        start = client.next_message(odometry, timeout=5).pose.pose
        teleop.press(b"\x1b[D", times=4)  # left arrow: turn counter-clockwise
        teleop.press(b"w", times=15)  # held down: the terminal repeats it
        moved = client.wait_for(odometry, where=lambda m: (
            abs(m.pose.pose.position.x - start.position.x)
            + abs(m.pose.pose.position.y - start.position.y)) >= 0.1)
        assert moved.pose.pose.orientation.z > start.orientation.z
        # released: stopped after the hold, without waiting for the node's timeout
        stopped = state(client, "pilot", where=lambda d: d["command"]["forward"] == 0.0,
                        timeout=5)
        assert stopped["command"]["turn"] == 0.0
        teleop.press(b"q")
        assert teleop.proc.wait(20) == 0, teleop.output()
        after = teleop.attributes()
    finally:
        client.stop_collecting(odometry)
        teleop.finish()
        client.edit("/cellworld/remove_agent", name="pilot")
    assert after == teleop.before, teleop.output()


@pytest.mark.parametrize("how", ["ctrl-c", "sigterm"])
def test_teleop_restores_the_terminal_on_ctrl_c_and_sigterm(node, tmp_path, how):
    teleop = Teleop("walker", tmp_path / "teleop.log")
    try:
        teleop.wait_until_driving()
        teleop.press(b"w", times=3)
        assert teleop.attributes() != teleop.before
        if how == "ctrl-c":
            teleop.press(b"\x03")  # the terminal's interrupt character: SIGINT to the teleop
        else:
            teleop.proc.send_signal(signal.SIGTERM)
        teleop.proc.wait(20)
        after = teleop.attributes()
    finally:
        code = teleop.finish()
    assert code == 0, teleop.output()
    assert after == teleop.before, teleop.output()
