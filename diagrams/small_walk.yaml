# The small humanoid (models/small_humanoid.sdf, 40 kg, 1.365 m, 27 DoF) walks six steps with the
# MPC: the Fig. 9 gait scaled to its size (lengths x 0.75, times x sqrt(0.75)): 0.15 m steps,
# 1.3 s per step, 0.4 s double support, CoM at 0.70 m, swing apex 6 cm.
# Run: drake-dcm simulate diagrams/small_walk.yaml --out out/small_walk   (add --no-mpc for fixed steps)
name: small_walk
robot: models/small_humanoid.yaml
plan:
  walk:
    num_steps: 6
    step_length: 0.15
    step_width: 0.19
    step_duration: 1.3
    double_support_duration: 0.4
reference:
  com_height: 0.70
  cop:
    cop_inward_offset: 0.015
mpc:
  enabled: true
  num_steps: 2
  num_segments: 5
  weights_preset: simulation
  reachability: {x_min: -0.15, x_max: 0.3, y_min: 0.13, y_max: 0.26}
control:
  contact:
    swing:
      lift_height: 0.06
