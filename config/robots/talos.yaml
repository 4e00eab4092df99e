# PAL Robotics Talos: a 1.75 m, 90 kg torque-capable humanoid, here as a stiff position-servoed
# robot like those of the paper. Its model ships in `example-robot-data` (URDF + STL, SRDF).
#
# Body, feet and steps below are computed from talos_reduced.urdf with the simulation's
# builder (sim_bridge, MuJoCo, half-sitting of the SRDF): total mass 90.27 kg; CoM 0.877 m
# above the soles; sole = the ankle_X_collision.stl footprint, 0.22 m x 0.13 m (rounded from
# 0.221 x 0.134), 0.107 m below the ankle (the URDF's sole links); sole centres 0.17 m apart;
# hip joints 0.748 m above the soles.
#
# Table I-style parameters (zmp_model, force_distribution, force_control): provisional, not
# identified by a fit; the tuning guideline's starting values (Sec. VII-A, step 1), checked
# in the MuJoCo closed loop walking forward at 0.15 m/s (test_humanoid_portability.py):
# - lambda = lambda_f = lambda_c = 40 1/s. With 10 1/s an 8 s walk had an IS-MPC failure
#   (primal infeasible at 3.25 s), the ZMP command jumped between the sole edges and the
#   base ended 0.14 m short; with 40 1/s: 15 s, 14 steps, no controller error, final error
#   0.06 m, max tilt 2.3 deg.
# - K_a = 0.01: single-support CoP error (measured - reference) RMS 3.1 mm (x) / 6.4 mm (y)
#   over an 8 s walk; 0.02 halves the lateral error (3.6 mm) but the walk is the same.
# - K_z = 1e-4, delta_d = 0.025 s, delta = 5 ms: the guideline's and JVRC-1's.
/**:
  ros__parameters:
    name: talos
    provisional: true
    body:
      mass_kg: 90.27
      com_height_m: 0.877
    feet:
      sole_length_m: 0.22
      sole_width_m: 0.13
      zmp_rect_x_m: 0.176  # 80 % of the sole
      zmp_rect_y_m: 0.104  # 80 % of the sole
    steps:
      box_x_m: 0.5  # about 0.7 x the hip-joint height above the soles
      box_y_m: 0.08  # keeps >= one sole width between the sole centres
      lateral_offset_m: 0.17  # sole centres in half-sitting
      max_yaw_rad: 0.4
      double_support_min_s: 0.1
      double_support_max_s: 0.5
      single_support_min_s: 0.4
      single_support_max_s: 1.2
      step_min_s: 0.5
      step_max_s: 1.5
      nominal_double_support_s: 0.2
      nominal_single_support_s: 0.7
      # Velocity limits: one nominal step (0.9 s) at the limit stays inside half the box.
      max_vx_mps: 0.25
      max_vy_mps: 0.04
      max_wz_radps: 0.4
    zmp_model:
      lambda_per_s: 40.0  # guideline start; 10 1/s chattered (header)
      delay_s: 0.025
    force_distribution:
      force_lambda_per_s: 40.0
      cop_lambda_per_s: 40.0
    force_control:
      ffdc_gain: 0.0001
      admittance_gain: 0.01
      wbc_period_s: 0.005
    # Ground under the soles (height and plane normal, low-passed): the swing lands on that
    # plane, tilted to it (walking_controller; the 5 deg slope of docs/terrain-diagnosis.md)
    ground:
      time_constant_s: 0.5
    model:
      description: example-robot-data
      binds_to: talos
      note: ""
      file: robots/talos_data/robots/talos_reduced.urdf
      base_body: base_link
      left_foot_body: leg_left_6_link
      right_foot_body: leg_right_6_link
      # Sole centre in the ankle link frame: the URDF's left/right_sole_link is 0.107 m
      # below it; x = centre of the ankle_X_collision.stl bounding box (x in [-0.116,
      # 0.105] m, y in [-0.067, 0.067] m, bottom at z = -0.1074 m).
      left_sole_position_m: [-0.006, 0.0, -0.107]
      right_sole_position_m: [-0.006, 0.0, -0.107]
      imu_body: imu_link  # on torso_2_link, rotated (rpy = pi, 0, pi/2) as in the URDF
      chest_body: torso_2_link  # the torso link above the waist joints (chest task)
      # Half-sitting: the SRDF's half_sitting group state (talos.srdf).
      half_sitting:
        arm_left_1_joint: 0.25847
        arm_left_2_joint: 0.173046
        arm_left_3_joint: -0.0002
        arm_left_4_joint: -0.525366
        arm_left_7_joint: 0.1
        arm_right_1_joint: -0.25847
        arm_right_2_joint: -0.173046
        arm_right_3_joint: 0.0002
        arm_right_4_joint: -0.525366
        arm_right_7_joint: 0.1
        leg_left_3_joint: -0.411354
        leg_left_4_joint: 0.859395
        leg_left_5_joint: -0.448041
        leg_left_6_joint: -0.001708
        leg_right_3_joint: -0.411354
        leg_right_4_joint: 0.859395
        leg_right_5_joint: -0.448041
        leg_right_6_joint: -0.001708
        torso_2_joint: 0.006761
      servo_kp: 20000.0
      servo_kd: 200.0
      armature: 0.1
