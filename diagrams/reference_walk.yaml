# Reference plan of the Fig. 9 gait: six steps, 1.5 s per step, 0.45 s double support,
# 0.2 m step length, 0.925 m CoM height, CoP 2 cm inside the feet.
# Run: drake-dcm reference diagrams/reference_walk.yaml --out out/reference
name: reference_walk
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
