<?xml version="1.0"?>
<package format="3">
  <name>closedloop_walking</name>
  <version>0.1.0</version>
  <description>
    Bipedal walking with closed-loop IS-MPC after Dallard et al., "Robust Bipedal Walking
    With Closed-Loop MPC: Adios Stabilizers" (IEEE T-RO 2025), for ROS 2 Jazzy.
  </description>
  <maintainer email="maintainers@closedloop-walking.invalid">closedloop_walking maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <!-- The numerical Python dependencies (numpy, scipy, proxsuite, pin, mujoco, ...) and the
       MCAP writer of recorder_node (mcap) are pinned in requirements.lock and installed
       with pip. -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
