"""The life of a node process: start, spin, end cleanly.

A node with lean endpoints (:class:`~closedloop_walking.nodes.executor.LeanEndpoints`: every
controller node and the bridge) spins on the
:class:`~closedloop_walking.nodes.executor.LeanExecutor`, any other on rclpy's
``SingleThreadedExecutor``.

Exit codes: 0 after Ctrl-C or SIGTERM (also when one arrives while the node is being built),
1 when building the node raises one of the errors that mean bad input (one FATAL line).

Profiling: with the environment variable :data:`PROFILE_VARIABLE` naming a directory, the
node's spin runs under cProfile and ``<directory>/<node name>.prof`` is written when it stops
(read it with ``pstats``; CONTRIBUTING.md, "Benchmark and profile").
"""

from __future__ import annotations

import cProfile
import os
import signal
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import rclpy
import yaml
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from closedloop_walking.nodes.executor import LeanEndpoints, LeanExecutor

PROFILE_VARIABLE = "CLOSEDLOOP_WALKING_PROFILE"
"""Names the directory of the nodes' profiles (module docstring); unset: no profiling."""


def params_files(argv: Sequence[str]) -> list[str]:
    """The ``--params-file`` arguments of a command line, in order."""
    return [argv[i + 1] for i in range(len(argv) - 1) if argv[i] == "--params-file"]


def _unreadable_file_error(files: Sequence[str]) -> str | None:
    """Why one of the parameter files cannot be read as YAML (rcl would say it in 2 lines)."""
    for name in files:
        try:
            yaml.safe_load(Path(name).read_text(encoding="utf-8"))
        except OSError as error:
            return f"{name}: cannot read file ({error.strerror})"
        except yaml.YAMLError as error:
            return f"{name}: invalid YAML: {' '.join(str(error).split())}"
    return None


def parameter_source(name: str, args: list[str] | None) -> str | None:
    """Where the node's parameters come from (for its error messages): the parameter files
    of the command line; None, after one FATAL line, if one of them cannot be read."""
    files = params_files(sys.argv if args is None else args)
    unreadable = _unreadable_file_error(files)
    if unreadable is not None:
        print(f"[FATAL] [{name}]: {unreadable}", file=sys.stderr)
        return None
    return ", ".join(files) if files else f"{name} (no --params-file given)"


def freeze_parameters(node: Node, descriptions: dict[str, tuple], rclpy_own) -> None:
    """Make every parameter of ``node`` read-only, described: a node parameter by the second
    item of its ``descriptions`` entry, any other one as robot configuration; rclpy's own
    (``rclpy_own`` names, ``qos_overrides.*``) are left alone."""
    for name, parameter in node.get_parameters_by_prefix("").items():
        if name in rclpy_own or name.startswith("qos_overrides."):
            continue
        description = descriptions.get(name, ("", "robot configuration, read at start"))[1]
        node.set_descriptor(name, ParameterDescriptor(
            description=description, type=parameter.type_.value, read_only=True
        ))  # fmt: skip


def node_main(
    name: str,
    make_node: Callable[[str], Node],
    fatal: tuple[type[Exception], ...],
    args: list[str] | None = None,
    on_exit: Callable[[Node], str] | None = None,
) -> int:
    """A node's entry point: the parameter-file pre-check (:func:`parameter_source`), then
    :func:`run_node` with ``make_node(source_name)``."""
    source_name = parameter_source(name, args)
    if source_name is None:
        return 1
    return run_node(lambda: make_node(source_name), name, fatal, args, on_exit)


def run_node(
    make_node: Callable[[], Node],
    name: str,
    fatal: tuple[type[Exception], ...],
    args: list[str] | None = None,
    on_exit: Callable[[Node], str] | None = None,
) -> int:
    """Build the node with ``make_node`` and spin it until the process is asked to stop.

    ``on_exit(node)`` runs before the node is destroyed (to finalize files); the line it
    returns is logged after, when the node's ``/rosout`` publisher is gone (a signal shuts the
    context down, so logging through it would fail).
    """
    rclpy.init(args=args)
    logger = rclpy.logging.get_logger(name)
    try:
        node = make_node()
    except fatal as error:
        logger.fatal(str(error))
        rclpy.try_shutdown()
        return 1
    except (KeyboardInterrupt, ExternalShutdownException):  # Ctrl-C while starting up
        rclpy.try_shutdown()
        return 0
    except Exception:
        if rclpy.ok():
            raise
        return 0  # SIGTERM while starting up: the context was shut down under us
    executor = None
    profile_dir = os.environ.get(PROFILE_VARIABLE)
    profile = cProfile.Profile() if profile_dir else None
    try:  # a signal right after the node is up (its ready line is out) lands here too
        if isinstance(node, LeanEndpoints):
            executor = LeanExecutor(node)
        else:
            executor = SingleThreadedExecutor()
            executor.add_node(node)
        if profile is not None:
            profile.enable()
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        if rclpy.ok():
            raise  # a signal during a take can surface as a RuntimeError once shut down
    finally:
        # stopping: a second SIGINT must not cut the finalization short (a double Ctrl-C;
        # bringup's parent-death signal comes once per exiting thread of bringup)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        if profile is not None:
            profile.disable()
            profile.dump_stats(os.path.join(profile_dir, f"{name}.prof"))
        line = on_exit(node) if on_exit is not None else ""
        if executor is not None:
            executor.shutdown()
        node.destroy_node()
        if line:
            logger.info(line)
        rclpy.try_shutdown()
    return 0
