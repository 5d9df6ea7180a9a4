# RobotConfig of models/small_humanoid.sdf (see models/README.md): 40 kg, 1.365 m, 21 joints.
# A scenario walks it with `robot: models/small_humanoid.yaml`. Its lengths are those of
# models/humanoid.sdf x 0.75, and so are the nominal values below, from the default RobotConfig
# (the big robot's): step width, fall height, reach and gyration radius x 0.75, the same joint
# seeds, and the CoM height that bends the knees about as much (0.85 rad against 0.77 rad).
model_path: models/small_humanoid.sdf
pelvis_body: base_link
torso_body: chest
left_foot_body: left_foot
right_foot_body: right_foot
left_sole_frame: left_sole
right_sole_frame: right_sole
knee_joints: [left_knee, right_knee]
nominal_com_height: 0.70  # m
nominal_step_width: 0.19  # m
nominal_joints:  # rad
  left_hip_pitch: -0.3
  right_hip_pitch: -0.3
  left_knee: 0.6
  right_knee: 0.6
  left_ankle_pitch: -0.3
  right_ankle_pitch: -0.3
  left_shoulder_roll: 0.15
  right_shoulder_roll: -0.15
  left_elbow: -0.4
  right_elbow: -0.4
fall_pelvis_height: 0.45  # m above the lower sole
reachability: {x_min: -0.15, x_max: 0.3, y_min: 0.13, y_max: 0.26, yaw_min: -0.4, yaw_max: 0.4}
gyration_radius: 0.225  # m
