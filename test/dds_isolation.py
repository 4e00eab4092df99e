"""Environment that isolates one test module's ROS graph (imported by the node tests).

A ROS domain of this test run, so no other graph on the machine is seen, and UDP-only Fast
DDS, so that no shared-memory files are made (a killed process would leave them in
/dev/shm). Each module passes its own ``offset``; the domain is the first of
``offset + 0..29`` (from one derived from this process's id) that is

- not locked by another test process of this machine: each domain taken is held with an
  exclusive ``flock`` on a file in the temporary directory until this process ends (tests
  run at once in two work trees once picked the same domain, and a bringup refused the
  other's graph as a stray one);
- empty: a probe node sees no other node in it for :data:`PROBE_S` (a graph of a process
  that takes no lock, e.g. an older checkout's tests).
"""

import fcntl
import os
import tempfile
import time
from pathlib import Path

PROBE_S = 1.0
"""Wall time the probe listens for other nodes in a candidate domain [s]."""
DOMAINS_PER_MODULE = 30
_HELD: dict[int, object] = {}  # domain -> its open lock file, held for this process's life


def _lock(domain: int) -> bool:
    """Take the machine-wide lock of ``domain`` for this process (False if another has it)."""
    if domain in _HELD:
        return True
    path = Path(tempfile.gettempdir()) / f"closedloop_walking_ros_domain_{domain}.lock"
    handle = path.open("a")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        handle.close()
        return False
    _HELD[domain] = handle
    return True


def _release(domain: int) -> None:
    handle = _HELD.pop(domain, None)
    if handle is not None:
        handle.close()


def domain_is_empty(domain: int, probe_s: float = PROBE_S) -> bool:
    """Whether a probe node in ``domain`` sees no other node for ``probe_s`` [s]."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    context = Context()
    rclpy.init(args=[], context=context, domain_id=domain)
    try:
        node = Node("domain_probe", context=context, start_parameter_services=False,
                    enable_rosout=False)  # fmt: skip
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        deadline = time.monotonic() + probe_s
        others = []
        while time.monotonic() < deadline and not others:
            executor.spin_once(timeout_sec=0.05)
            others = [n for n in node.get_node_names() if n != "domain_probe"]
        executor.shutdown()
        node.destroy_node()
        return not others
    finally:
        rclpy.try_shutdown(context=context)


def free_domain(offset: int) -> int:
    """The first domain of ``offset + 0..29``, from one derived from this process's id,
    that this process could lock and found empty (module docstring)."""
    first = os.getpid() % DOMAINS_PER_MODULE
    for k in range(DOMAINS_PER_MODULE):
        domain = offset + (first + k) % DOMAINS_PER_MODULE
        if not _lock(domain):
            continue
        if domain_is_empty(domain):
            return domain
        _release(domain)
    raise RuntimeError(f"no free ROS domain in {offset}..{offset + DOMAINS_PER_MODULE - 1}")


def dds_settings(offset: int, log_dir: Path) -> dict[str, str]:
    """Variables for the test process and the nodes it starts (a free domain of
    ``offset + 0..29``)."""
    os.environ.setdefault("ROS_LOG_DIR", str(log_dir))  # the probe's rclpy.init needs one
    os.environ.setdefault("FASTDDS_BUILTIN_TRANSPORTS", "UDPv4")  # the probe's: no /dev/shm
    return {
        "ROS_DOMAIN_ID": str(free_domain(offset)),
        "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4",
        "RCUTILS_COLORIZED_OUTPUT": "0",
        "ROS_LOG_DIR": str(log_dir),
    }
