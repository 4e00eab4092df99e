"""``teleop_keyboard``: drive the walk from a terminal, publishing ``/cmd_vel``.

Keys (lower or upper case)::

    w / s    forward / backward     (v_x += / -= linear_step_mps)
    a / d    left / right           (v_y += / -= linear_step_mps)
    q / e    turn left / right      (ω_z += / -= angular_step_radps)
    space    stop (zero command)
    x        quit (also Ctrl-C, Ctrl-D)

The terminal is put in raw mode (termios) and restored on every exit. The current command
is published at ``rate_hz`` (10 Hz) of wall time, whether or not a key was pressed, so that
the planner's stale-command stop (``footstep_planner_node``'s ``command_timeout_s``) fires
only when this program is gone; a zero command is sent on the way out. Each component is a
whole number of steps, at most ``max_linear_mps`` (``max_angular_radps``) in magnitude; the
robot's own limits are the planner's. :func:`apply_key` is the key → command logic, pure.

Parameters (``--ros-args -p name:=value``): ``linear_step_mps`` (0.05), ``angular_step_radps``
(0.1), ``max_linear_mps`` (0.5), ``max_angular_radps`` (1.0), ``rate_hz`` (10.0). Exit codes:
0 after quitting, 1 without a terminal or with a bad parameter.
"""

from __future__ import annotations

import math
import os
import select
import sys
import termios
import time
import tty
from dataclasses import dataclass

import rclpy
from geometry_msgs.msg import Twist
from rclpy.exceptions import ParameterException
from rclpy.node import Node

from closedloop_walking.core.footstep_planner import VelocityCommand
from closedloop_walking.nodes import messages as m

ZERO_REPEATS = 5
"""Zero commands sent on quitting, 20 ms apart."""
NODE_NAME = "teleop_keyboard"
QUIT_KEYS = frozenset("x\x03\x04")
"""x, Ctrl-C and Ctrl-D (raw mode turns the last two into plain characters)."""
STOP_KEY = " "
MOVES = {
    "w": (1, 0, 0),
    "s": (-1, 0, 0),
    "a": (0, 1, 0),
    "d": (0, -1, 0),
    "q": (0, 0, 1),
    "e": (0, 0, -1),
}
"""Key → change of (v_x, v_y, ω_z) in steps."""
ESCAPE_WAIT_S = 0.01
"""How long the rest of an escape sequence may take to follow its ESC [s]."""
HELP = "w/s forward/back, a/d left/right, q/e turn, space stop, x quit"


@dataclass(frozen=True)
class TeleopSteps:
    """Step sizes and bounds of the keyboard's command (every value > 0)."""

    linear_mps: float = 0.05
    angular_radps: float = 0.1
    max_linear_mps: float = 0.5
    max_angular_radps: float = 1.0

    def max_counts(self) -> tuple[int, int, int]:
        """The most steps each component can take (v_x, v_y, ω_z)."""
        linear = math.floor(self.max_linear_mps / self.linear_mps + 1e-9)
        return linear, linear, math.floor(self.max_angular_radps / self.angular_radps + 1e-9)


@dataclass(frozen=True)
class KeyState:
    """The command as whole numbers of steps (exact: no sum of floats drifts)."""

    vx: int = 0
    vy: int = 0
    wz: int = 0

    def command(self, steps: TeleopSteps) -> VelocityCommand:
        return VelocityCommand(
            self.vx * steps.linear_mps, self.vy * steps.linear_mps, self.wz * steps.angular_radps
        )


def apply_key(state: KeyState, key: str, steps: TeleopSteps) -> KeyState | None:
    """The state after ``key`` (one character or escape sequence; None: quit). Unknown keys
    change nothing; a component at its bound stays there."""
    if key in QUIT_KEYS or key.lower() in QUIT_KEYS:
        return None
    if key == STOP_KEY:
        return KeyState()
    move = MOVES.get(key.lower())
    if move is None:
        return state
    bounds = steps.max_counts()
    vx, vy, wz = (
        max(-bound, min(bound, value + change))
        for value, change, bound in zip((state.vx, state.vy, state.wz), move, bounds, strict=True)
    )
    return KeyState(vx, vy, wz)


def describe(command: VelocityCommand) -> str:
    """One status line for the terminal."""
    return (
        f"vx {command.vx_mps:+.2f} m/s  vy {command.vy_mps:+.2f} m/s  "
        f"wz {command.wz_radps:+.2f} rad/s"
    )


def _settings(node: Node) -> tuple[TeleopSteps, float]:
    """The steps and the publication rate [Hz] from the node's parameters (all > 0)."""
    defaults = TeleopSteps()
    names = {
        "linear_step_mps": defaults.linear_mps,
        "angular_step_radps": defaults.angular_radps,
        "max_linear_mps": defaults.max_linear_mps,
        "max_angular_radps": defaults.max_angular_radps,
        "rate_hz": 10.0,
    }
    values = {name: node.declare_parameter(name, default).value for name, default in names.items()}
    for name, value in values.items():
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{name}: must be finite and > 0, got {value}")
    steps = TeleopSteps(*(values[name] for name in list(names)[:4]))
    return steps, values["rate_hz"]


class _Terminal:
    """Raw mode on a terminal's file descriptor, restored on exit."""

    def __init__(self, fd: int) -> None:
        self.fd = fd
        self.saved = termios.tcgetattr(fd)

    def __enter__(self) -> _Terminal:
        tty.setraw(self.fd)
        return self

    def __exit__(self, *exc) -> None:
        termios.tcsetattr(self.fd, termios.TCSADRAIN, self.saved)

    def read_key(self, timeout_s: float) -> str | None:
        """One key, or None after ``timeout_s`` [s]: a character, or a whole escape
        sequence (an arrow is ``ESC [ A``: read as one key, it cannot pass for an ``A``)."""
        if not select.select([self.fd], [], [], max(timeout_s, 0.0))[0]:
            return None
        data = os.read(self.fd, 1)
        if not data:
            return "\x04"  # end of file: quit
        if data == b"\x1b":
            data += self._escape_sequence_rest()
        return data.decode("latin-1")

    def _escape_sequence_rest(self) -> bytes:
        """After an ESC: ``[`` or ``O``, parameters, up to the final byte (0x40-0x7E); or one
        character (Alt+key); or nothing (the Esc key alone)."""
        rest = b""
        while select.select([self.fd], [], [], ESCAPE_WAIT_S)[0]:
            rest += os.read(self.fd, 1)
            if len(rest) == 1 and rest not in (b"[", b"O"):
                break
            if len(rest) > 1 and 0x40 <= rest[-1] <= 0x7E:
                break
        return rest


def _show(text: str) -> None:
    sys.stdout.write(f"\r{text}\x1b[K")
    sys.stdout.flush()


def _drive(node: Node, terminal: _Terminal, steps: TeleopSteps, rate_hz: float) -> None:
    """Read keys and publish the command at ``rate_hz`` until quit or shutdown."""
    publisher = node.create_publisher(Twist, m.CMD_VEL_TOPIC, 10)
    state, period_s = KeyState(), 1.0 / rate_hz
    sys.stdout.write(f"teleop_keyboard on {m.CMD_VEL_TOPIC}: {HELP}\r\n")
    _show(describe(state.command(steps)))
    next_s = time.monotonic()
    while rclpy.ok():
        key = terminal.read_key(next_s - time.monotonic())
        if key is not None:
            new = apply_key(state, key, steps)
            if new is None:
                break
            if new != state:
                state = new
                _show(describe(state.command(steps)))
        if time.monotonic() >= next_s:
            publisher.publish(m.velocity_command_to_twist(state.command(steps)))
            next_s = max(next_s + period_s, time.monotonic())
    # the zero on the way out, a few times: /cmd_vel is best effort, and a message sent just
    # before the process ends can be lost (seen once in a loaded test run)
    for _ in range(ZERO_REPEATS if rclpy.ok() else 0):
        publisher.publish(m.velocity_command_to_twist(VelocityCommand()))
        time.sleep(0.02)
    sys.stdout.write("\r\n")


def main(args: list[str] | None = None) -> int:
    """Entry point of ``teleop_keyboard``."""
    if not sys.stdin.isatty():
        print(f"[FATAL] [{NODE_NAME}]: stdin is not a terminal: run it in one", file=sys.stderr)
        return 1
    rclpy.init(args=args)
    node = Node(NODE_NAME)
    try:
        steps, rate_hz = _settings(node)
        with _Terminal(sys.stdin.fileno()) as terminal:
            _drive(node, terminal, steps, rate_hz)
    except (ValueError, ParameterException) as error:
        node.get_logger().fatal(str(error))
        return 1
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
