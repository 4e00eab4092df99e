"""Environment that isolates one test module's ROS graph (imported by the node tests).

A ROS domain of this test run, so no other graph on the machine is seen, and UDP-only Fast
DDS, so that no shared-memory files are made (a killed process would leave them in
/dev/shm). Each module passes its own ``offset`` so that two modules never share a domain.
"""

import os
from pathlib import Path


def dds_settings(offset: int, log_dir: Path) -> dict[str, str]:
    """Variables for the test process and the nodes it starts (domain ``offset`` + 0..29)."""
    return {
        "ROS_DOMAIN_ID": str(offset + os.getpid() % 30),
        "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4",
        "RCUTILS_COLORIZED_OUTPUT": "0",
        "ROS_LOG_DIR": str(log_dir),
    }
