# RobotConfig of models/humanoid.sdf (see models/README.md): 77.5 kg, 1.82 m, 32 joints. These are
# the defaults of RobotConfig (drake_dcm/robot/config.py), which a scenario without a `robot:`
# section uses; `robot: models/humanoid.yaml` names the same robot. Copy it to describe another.
model_path: models/humanoid.sdf
pelvis_body: pelvis
torso_body: torso
left_foot_body: l_ankle_roll_link
right_foot_body: r_ankle_roll_link
left_sole_frame: l_sole
right_sole_frame: r_sole
knee_joints: [l_knee, r_knee]
nominal_com_height: 0.925  # m
nominal_step_width: 0.25  # m
nominal_joints:  # rad
  l_hip_pitch: -0.3
  r_hip_pitch: -0.3
  l_knee: 0.6
  r_knee: 0.6
  l_ankle_pitch: -0.3
  r_ankle_pitch: -0.3
  l_shoulder_roll: 0.15
  r_shoulder_roll: -0.15
  l_elbow: -0.4
  r_elbow: -0.4
fall_pelvis_height: 0.6  # m above the lower sole
reachability: {x_min: -0.2, x_max: 0.4, y_min: 0.175, y_max: 0.35, yaw_min: -0.4, yaw_max: 0.4}
gyration_radius: 0.3  # m
