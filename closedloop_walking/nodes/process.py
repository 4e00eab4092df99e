"""The life of a node process: start, spin on a SingleThreadedExecutor, end cleanly.

Exit codes: 0 after Ctrl-C or SIGTERM (also when one arrives while the node is being built),
1 when building the node raises one of the errors that mean bad input (one FATAL line).
"""

from __future__ import annotations

from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node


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
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        line = on_exit(node) if on_exit is not None else ""
        executor.shutdown()
        node.destroy_node()
        if line:
            logger.info(line)
        rclpy.try_shutdown()
    return 0
