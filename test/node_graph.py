"""Node processes and the test process's side of their ROS graph (imported by node tests).

:class:`NodeProcess` is a started node whose stderr goes to a file; :func:`process_launcher`
starts them and ends each one by its pid; :class:`GraphClient` is an rclpy node of the test
process in its own context, with spinning helpers. Isolation (domain, transports) comes from
:mod:`dds_isolation` through the environment given to :func:`process_launcher`.
"""

import os
import signal
import subprocess
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node


class NodeProcess:
    """A started node process and the file its stdout and stderr go to."""

    def __init__(self, process: subprocess.Popen, stderr_path: Path):
        self.process = process
        self.stderr_path = stderr_path

    def stderr(self) -> str:
        return self.stderr_path.read_text(encoding="utf-8", errors="replace")

    def wait_for_log(self, text: str, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while text not in self.stderr():
            assert self.process.poll() is None, f"the node exited:\n{self.stderr()}"
            assert time.monotonic() < deadline, f"no {text!r} in the log:\n{self.stderr()}"
            time.sleep(0.02)


def process_launcher(
    env: dict[str, str], directory: Path, cwd: Path, timeout_s: float
) -> Iterator[Callable[[list[str]], NodeProcess]]:
    """Generator for a fixture: yields ``start(command)``, then kills what is still running."""
    started: list[subprocess.Popen] = []

    def start(command: list[str]) -> NodeProcess:
        stderr_path = directory / f"node_{len(started)}.stderr"
        with stderr_path.open("wb") as stderr:
            process = subprocess.Popen(
                command, cwd=cwd, env=env, stdin=subprocess.DEVNULL, stdout=stderr, stderr=stderr
            )
        started.append(process)
        return NodeProcess(process, stderr_path)

    yield start
    for process in started:
        if process.poll() is None:
            os.kill(process.pid, signal.SIGKILL)
        process.wait(timeout=timeout_s)


class GraphClient:
    """An rclpy node of the test process, in its own context, spun on demand."""

    def __init__(self, name: str, timeout_s: float):
        self.timeout_s = timeout_s
        self.context = Context()
        rclpy.init(args=[], context=self.context)
        self.node = Node(
            name, context=self.context, start_parameter_services=False, enable_rosout=False
        )
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, condition, what: str, timeout_s: float | None = None) -> None:
        deadline = time.monotonic() + (self.timeout_s if timeout_s is None else timeout_s)
        while not condition():
            assert time.monotonic() < deadline, f"timed out waiting for {what}"
            self.executor.spin_once(timeout_sec=0.01)

    def spin_for(self, duration_s: float) -> None:
        deadline = time.monotonic() + duration_s
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.01)

    def wait_for_matches(self, publishers, subscriptions, what: str) -> None:
        """Until every endpoint has a match, plus a margin for the other side's match (a
        volatile sample sent before a reader matched is lost)."""
        self.spin_until(
            lambda: (
                all(p.get_subscription_count() >= 1 for p in publishers)
                and all(s.get_publisher_count() >= 1 for s in subscriptions)
            ),
            what,
        )
        self.spin_for(0.2)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)
