# HRP-5P (AIST), one of the five robots of the paper (Table I, Sec. VII).
#
# Sources:
# - mass 101 kg, stature 1.82 m: AIST press release of 16 Nov 2018 and Kaneko et al.,
#   "Humanoid robot HRP-5P: an electrically actuated humanoid robot with high-power and
#   wide-range joints", IEEE RA-L 4(2), 2019.
# - CoM height: not published. ESTIMATE 0.91 m = 0.5 x stature, the ratio of HRP-4
#   (0.76 / 1.51) and HRP-2KAI (0.85 / 1.71) in the authors' public configuration.
# - sole: not published. ESTIMATE 0.24 m x 0.14 m, sized so that the ZMP rectangle of the
#   authors' public configuration (isri-aist/ismpc_walking, 0.20 m x 0.12 m) is 83-86 % of it.
# - sole-centre distance 0.20 m: ismpc_walking's feet distance for hrp5_p.
# - ZMP model, force distribution and force control: Table I of the paper (identified on the
#   real robot). Step box, timings and velocity limits: chosen here for a 1.8 m robot.
/**:
  ros__parameters:
    name: hrp5p
    provisional: false
    body:
      mass_kg: 101.0
      com_height_m: 0.91
    feet:
      sole_length_m: 0.24
      sole_width_m: 0.14
      zmp_rect_x_m: 0.20  # 83 % of the sole
      zmp_rect_y_m: 0.12  # 86 % of the sole
    steps:
      box_x_m: 0.5
      box_y_m: 0.12  # keeps one sole width (0.14 m) between the sole centres
      lateral_offset_m: 0.20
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
      max_vy_mps: 0.06
      max_wz_radps: 0.4
    zmp_model:  # Table I
      lambda_per_s: 15.0
      delay_s: 0.025
    force_distribution:  # Table I
      force_lambda_per_s: 15.0
      cop_lambda_per_s: 15.0
    force_control:  # Table I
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
      note: >-
        No public model of HRP-5P. PAL Talos (90.3 kg, about 1.75 m) is the packaged humanoid
        closest in mass and stature to HRP-5P (101 kg, 1.82 m).
      # Model keys below: those of talos.yaml (the bound model); the sole contact boxes
      # are this robot's soles (feet:), so the controller's support polygon is simulated.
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
