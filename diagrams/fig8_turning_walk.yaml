# Fig. 8: six steps turning 0.9 rad with the MPC: 1.0 s steps, 0.3 s double support, 0.3 m.
# MPC: m = 2 steps, L = 5 segments, the Simulation weights of Table I, re-solved every 0.05 s.
# Run: drake-dcm simulate diagrams/fig8_turning_walk.yaml --out out/fig8_turning_walk   (add --no-mpc for the baseline)
name: fig8_turning_walk
plan:
  walk:
    num_steps: 6
    step_length: 0.3
    step_width: 0.25
    total_yaw: 0.9
    step_duration: 1.0
    double_support_duration: 0.3
reference:
  com_height: 0.925
  cop:
    cop_inward_offset: 0.02
mpc:
  enabled: true
  num_steps: 2
  num_segments: 5
  weights_preset: simulation
