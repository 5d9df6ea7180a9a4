# Fig. 5: a four-step plan with 2 s steps turning 0.6 rad; the first two steps are optimised,
# with the "Plan" weights of Table I and the reachability box of section V.
# Run: drake-dcm plan diagrams/fig5_turn_plan.yaml --out out/fig5
name: fig5_turn_plan
plan:
  walk:
    num_steps: 4
    step_length: 0.2
    step_width: 0.25
    total_yaw: 0.6
    step_duration: 2.0
    double_support_duration: 0.5
reference:
  com_height: 0.925
mpc:
  num_steps: 2
  num_segments: 5
  weights_preset: plan
  reachability: {x_min: -0.2, x_max: 0.4, y_min: 0.175, y_max: 0.35}
