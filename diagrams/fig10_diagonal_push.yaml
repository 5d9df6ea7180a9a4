# Fig. 10: the Fig. 9 plan with a 175 N lateral + 200 N forward push on the torso for 0.1 s midway through the third step.
# MPC: m = 2 steps, L = 5 segments, the Simulation weights of Table I, re-solved every 0.05 s.
# Run: drake-dcm simulate diagrams/fig10_diagonal_push.yaml --out out/fig10_diagonal_push   (add --no-mpc for the baseline)
name: fig10_diagonal_push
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
push:
  force: [200.0, 175.0, 0.0]  # N, world frame (+x forward, +y left)
  step: 3        # the third step (its left foot swings)
  phase: 0.5     # midway through its single support
  duration: 0.1
  body: torso
