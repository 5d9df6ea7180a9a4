# Six steps on fixed footsteps, the Fig. 9 gait: 1.5 s steps, 0.45 s double support, 0.2 m
# step length. Passes when it does not fall, every touchdown is within 1 cm of the
# plan and the RMS DCM error is below 3 cm.
# Run: drake-dcm simulate diagrams/walk_fixed.yaml --out out/walk_fixed
name: walk_fixed
plan:
  walk:
    num_steps: 6
    step_length: 0.2
    step_width: 0.25
    step_duration: 1.5
    double_support_duration: 0.45
reference:
  com_height: 0.925
  cop:
    cop_inward_offset: 0.02
mpc:
  enabled: false  # fixed footsteps; the MPC scenarios are fig7-fig10
