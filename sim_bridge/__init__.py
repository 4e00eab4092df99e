"""MuJoCo simulation of real humanoids (no ROS here; the rclpy node sits on top).

- :mod:`sim_bridge.robot_builder`: a floating-base model from a packaged URDF/MJCF and the
  robot's YAML (servos, sole plates with F/T sensors, IMU, half-sitting).
- :mod:`sim_bridge.terrain`: flat, uneven, slope and soft ground.
- :mod:`sim_bridge.disturbances`: pushes (force/torque or impulse on a named body).
- :mod:`sim_bridge.simulator`: :class:`~sim_bridge.simulator.Simulator` and its
  :class:`~sim_bridge.simulator.Observation`.
- :mod:`sim_bridge.contacts`: ground truth from MuJoCo's contact forces.
- :mod:`sim_bridge.sim_check`: ``closedloop-walking sim-check``.
- :mod:`sim_bridge.gl_backend`, :mod:`sim_bridge.scene_renderer`, :mod:`sim_bridge.video_writer`:
  offscreen pictures and MP4 videos of a run.
"""

from sim_bridge.gl_backend import import_mujoco, prefer_egl

prefer_egl()  # before any module of the package imports mujoco (it reads MUJOCO_GL once)
import_mujoco()
