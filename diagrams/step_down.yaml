# Off a 0.12 m platform at the Fig. 7 pace, with the MPC: six 0.35 m steps of 1.0 s with 0.3 s
# double support; the first two land on the platform, the rest on the ground
# (`walk.step_heights`, relative to `walk.ground_z`, the platform top where the robot starts).
# The CoM height (robot and reference) is 0.8 m: the swing leg (0.96 m long) must reach 0.12 m
# below the stance sole before the CoM comes down, in double support after the touchdown.
# The riser is at x = 0.875, halfway between the steps at 0.7 and 1.05: the soles (+-0.135 m
# along x) stay 4 cm from it, room for the MPC's step adjustments, which keep each step's height.
# Run: drake-dcm simulate diagrams/step_down.yaml --out out/step_down   (add --no-mpc for the baseline)
name: step_down
robot:
  nominal_com_height: 0.8
plan:
  walk:
    num_steps: 6
    step_length: 0.35
    step_width: 0.25
    step_duration: 1.0
    double_support_duration: 0.3
    ground_z: 0.12
    step_heights: [0.0, 0.0, -0.12, -0.12, -0.12, -0.12]
plant:
  terrain:  # the platform: x from -0.5 to the riser at 0.875
    - {center: [0.1875, 0.0, 0.06], size: [1.375, 1.2, 0.12]}
reference:
  com_height: 0.8
  cop:
    cop_inward_offset: 0.02
mpc:
  enabled: true
  num_steps: 2
  num_segments: 5
  weights_preset: simulation
