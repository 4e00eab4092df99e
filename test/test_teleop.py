"""teleop_keyboard: the key → command function, and the program in a pseudo-terminal.

The program test runs the console script with a pty as its terminal, types keys into it,
reads ``/cmd_vel`` from this process over DDS (isolation as in the other node tests) and
checks that the terminal settings are given back exactly on exit.
"""

import os
import select
import subprocess
import sys
import termios
import time
from pathlib import Path

import pytest
from dds_isolation import dds_settings
from geometry_msgs.msg import Twist
from node_graph import GraphClient

from closedloop_walking.core.footstep_planner import VelocityCommand
from closedloop_walking.nodes import messages as m
from closedloop_walking.nodes.teleop_keyboard import KeyState, TeleopSteps, apply_key

pytestmark = pytest.mark.slow  # long simulations or ROS processes: not in `make test-fast`

STEPS = TeleopSteps()  # 0.05 m/s, 0.1 rad/s; at most 0.5 m/s, 1.0 rad/s
CONSOLE_SCRIPT = Path(sys.executable).with_name("teleop_keyboard")
REPO_ROOT = Path(__file__).resolve().parents[1]
TIMEOUT_S = 10.0


def press(keys, steps: TeleopSteps = STEPS):
    """The state after typing ``keys`` (a string of characters or a list of keys)."""
    state = KeyState()
    for key in keys:
        state = apply_key(state, key, steps)
        if state is None:
            return None
    return state


def test_each_key_moves_one_component_by_one_step():
    assert press("w") == KeyState(1, 0, 0) and press("s") == KeyState(-1, 0, 0)
    assert press("a") == KeyState(0, 1, 0) and press("d") == KeyState(0, -1, 0)  # y left
    assert press("q") == KeyState(0, 0, 1) and press("e") == KeyState(0, 0, -1)  # z up: left
    assert press("WAQ") == KeyState(1, 1, 1)  # upper case alike
    command = press("wwwadq").command(STEPS)
    assert command == VelocityCommand(3 * 0.05, 0.0, 0.1)
    assert press("wwws") == KeyState(2, 0, 0)


def test_space_stops_x_and_control_keys_quit_and_other_keys_do_nothing():
    assert press("wwqa ") == KeyState()
    for quit_key in ("x", "X", "\x03", "\x04"):
        assert press("ww" + quit_key) is None
    assert press(["w", "z", "1", "\x1b[A", "\x1b[D", "\x1b", "\r"]) == KeyState(1, 0, 0)


def test_components_saturate_at_their_bounds():
    assert press("w" * 25) == KeyState(10, 0, 0)  # 0.5 m/s / 0.05
    assert press("s" * 25).command(STEPS).vx_mps == -0.5
    assert press("e" * 25) == KeyState(0, 0, -10)  # 1.0 rad/s / 0.1
    odd = TeleopSteps(linear_mps=0.3, angular_radps=0.7, max_linear_mps=1.0)
    assert press("w" * 5 + "q" * 5, steps=odd) == KeyState(3, 0, 1)  # floor(1/0.3), floor(1/0.7)
    assert press("ws" * 7) == KeyState()


@pytest.fixture(scope="module")
def dds_env(tmp_path_factory):
    settings = dds_settings(100, tmp_path_factory.mktemp("ros_log"))
    with pytest.MonkeyPatch.context() as patch:
        for key, value in settings.items():
            patch.setenv(key, value)
        yield dict(os.environ)


def command() -> list[str]:
    if CONSOLE_SCRIPT.exists():
        return [str(CONSOLE_SCRIPT)]
    return [sys.executable, "-m", "closedloop_walking.nodes.teleop_keyboard"]


def test_publishes_the_typed_command_at_10_hz_and_gives_the_terminal_back(dds_env, tmp_path):
    client = GraphClient("teleop_test", TIMEOUT_S)
    received: list[tuple[float, VelocityCommand]] = []
    client.node.create_subscription(
        Twist,
        m.CMD_VEL_TOPIC,
        lambda msg: received.append((time.monotonic(), m.velocity_command_from_twist(msg))),
        m.CMD_VEL_QOS,
    )
    master, slave = os.openpty()
    before = termios.tcgetattr(slave)
    stderr_path = tmp_path / "teleop.stderr"
    with stderr_path.open("wb") as stderr:
        process = subprocess.Popen(
            command(), stdin=slave, stdout=slave, stderr=stderr, env=dds_env, cwd=REPO_ROOT
        )
    screen = b""

    def read_screen():
        nonlocal screen
        while select.select([master], [], [], 0)[0]:
            screen += os.read(master, 4096)

    try:
        client.spin_until(lambda: received, "a first /cmd_vel")
        assert received[-1][1] == VelocityCommand()
        os.write(master, b"ww\x1b[A\x1bOBq")  # arrows (CSI and SS3) are not a, b
        want = VelocityCommand(2 * 0.05, 0.0, 0.1)
        client.spin_until(lambda: received[-1][1] == want, "the typed command")
        start = len(received)
        client.spin_for(1.0)
        assert all(c == want for _, c in received[start:])
        times = [t for t, _ in received[start:]]
        rate_hz = (len(times) - 1) / (times[-1] - times[0])
        assert 8.0 <= rate_hz <= 12.0, rate_hz  # 10 Hz of wall time (loose: a busy machine)
        read_screen()
        assert b"vx +0.10 m/s  vy +0.00 m/s  wz +0.10 rad/s" in screen
        assert termios.tcgetattr(slave)[3] & termios.ECHO == 0  # raw mode while it runs
        os.write(master, b"x")
        assert process.wait(timeout=TIMEOUT_S) == 0, stderr_path.read_text()
        client.spin_for(0.3)
        assert received[-1][1] == VelocityCommand()  # a zero command on the way out
        assert termios.tcgetattr(slave) == before  # the terminal as it was
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
        os.close(master)
        os.close(slave)
        client.close()


def test_without_a_terminal_it_exits_with_one_line(dds_env):
    result = subprocess.run(
        command(),
        stdin=subprocess.DEVNULL,
        capture_output=True,
        text=True,
        env=dds_env,
        timeout=TIMEOUT_S,
    )
    lines = [line for line in (result.stdout + result.stderr).splitlines() if line.strip()]
    assert result.returncode == 1 and len(lines) == 1 and "not a terminal" in lines[0]
