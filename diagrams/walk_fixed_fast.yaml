# Six steps on fixed footsteps, the Fig. 7 gait: 1.0 s steps, 0.3 s double support, 0.35 m
# step length. Passes when it does not fall.
# Run: drake-dcm simulate diagrams/walk_fixed_fast.yaml --out out/walk_fixed_fast
name: walk_fixed_fast
plan:
  walk:
    num_steps: 6
    step_length: 0.35
    step_width: 0.25
    step_duration: 1.0
    double_support_duration: 0.3
reference:
  com_height: 0.925
  cop:
    cop_inward_offset: 0.02
mpc:
  enabled: false  # fixed footsteps; the MPC scenarios are fig7-fig10
