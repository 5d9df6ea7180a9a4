# Fig. 6: six steps with the Fig. 5 parameters but T = 0.75 (low weight on step placement);
# all six steps are optimised.
# Run: drake-dcm plan diagrams/fig6_six_step_plan.yaml --out out/fig6
name: fig6_six_step_plan
plan:
  walk:
    num_steps: 6
    step_length: 0.2
    step_width: 0.25
    total_yaw: 0.6
    step_duration: 2.0
    double_support_duration: 0.5
reference:
  com_height: 0.925
mpc:
  num_steps: 6
  num_segments: 5
  weights_preset: plan
  weights: {T: 0.75}
  reachability: {x_min: -0.2, x_max: 0.4, y_min: 0.175, y_max: 0.35}
