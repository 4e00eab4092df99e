"""Build script of the closedloop_walking ament_python package (colcon or pip)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "closedloop_walking"

setup(
    name=PACKAGE,
    version="0.1.0",
    description="Bipedal walking with closed-loop IS-MPC (Dallard et al., IEEE T-RO 2025)",
    license="Apache-2.0",
    python_requires=">=3.10",
    # Dependencies are pinned in requirements.lock (pip) and package.xml (ROS).
    install_requires=[],
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config/robots", sorted(glob("config/robots/*.yaml"))),
    ],
    zip_safe=False,
    entry_points={
        "console_scripts": [
            "closedloop-walking = closedloop_walking.cli:main",
            "feasibility_node = closedloop_walking.nodes.feasibility_node:main",
            "footstep_planner_node = closedloop_walking.nodes.footstep_planner_node:main",
            "force_distribution_node = closedloop_walking.nodes.force_distribution_node:main",
            "mpc_node = closedloop_walking.nodes.mpc_node:main",
            "recorder_node = closedloop_walking.nodes.recorder_node:main",
            "sim_bridge_node = sim_bridge.sim_bridge_node:main",
            "teleop_keyboard = closedloop_walking.nodes.teleop_keyboard:main",
            "walking_controller_node = closedloop_walking.nodes.walking_controller_node:main",
            "wbc_node = closedloop_walking.nodes.wbc_node:main",
        ],
    },
)
