# The small humanoid (models/small_humanoid.yaml) on the small_walk gait with a lateral push on
# its chest for 0.1 s midway through the third step, the Fig. 9 experiment scaled to its size.
# Run: drake-dcm simulate diagrams/small_push.yaml --out out/small_push   (add --no-mpc for fixed steps)
name: small_push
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
push:
  force: [0.0, 120.0, 0.0]  # N, world frame (+y left): 31% of its weight (the paper: 26%)
  step: 3        # the third step (its left foot swings)
  phase: 0.5     # midway through its single support
  duration: 0.1
  body: chest
