# Fig. 9 with step timing adaptation: the fig9 gait and push (200 N lateral on the torso for 0.1 s midway through the third step), m = 2, and the MPC also choosing when the current swing lands (0.05 s grid down to 0.5 s of single support).
# Run: drake-dcm simulate diagrams/fig9_timing.yaml --out out/fig9_timing
name: fig9_timing
plan:
  walk:
    num_steps: 6
    step_length: 0.2
    step_width: 0.25
    total_yaw: 0.0
    step_duration: 1.5
    double_support_duration: 0.45
reference:
  com_height: 0.925
  cop:
    cop_inward_offset: 0.02
mpc:
  enabled: true
  num_steps: 2
  num_segments: 5
  weights_preset: simulation
  timing:
    enabled: true
    min_single_support: 0.5
    grid: 0.05
    weight: 0.5
    adapt_next: false
    min_remaining: 0.15
push:
  force: [0.0, 200.0, 0.0]  # N, world frame (+x forward, +y left)
  step: 3        # the third step (its left foot swings)
  phase: 0.5     # midway through its single support
  duration: 0.1
  body: torso
