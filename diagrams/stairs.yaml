# Up two stairs and down again, with the MPC: 0.1 m rises, 0.6 m treads, two steps per tread
# (0.25 m along a tread, 0.35 m across a riser), 1.5 s steps with 0.45 s double support.
# The time-varying omega(t) follows the CoM height plan: 0.85 m above the reference CoP, which
# climbs and descends with the feet, with minimum-jerk height changes in double support.
#
# The CoM height is 0.85 m (robot and reference), not the default 0.925 m: at 0.925 m the hips
# are 0.9 m above the soles, and the trailing leg (0.96 m long) would be stretched straight when
# the CoM rises onto the next tread while that foot is still on the one below.
#
# Layout (x of the sole centres; the soles, corner spheres included, reach +-0.135 m along x):
#   ground  z = 0.0: 0.25 0.50 | riser x = 0.675 | tread 1 z = 0.1: 0.85 1.10 | riser 1.275 |
#   tread 2 z = 0.2: 1.45 1.70 | riser 1.875 | tread 3 z = 0.1: 2.05 2.30 | riser 2.475 |
#   ground  z = 0.0: 2.65 2.65.
# Every sole is 4 cm from the nearest riser or edge (0.35 / 2 - 0.135). The MPC keeps each
# step's height when it moves the step in x, y and yaw, so a step must land on the tread it was
# planned on: it moves these steps by up to about 2 cm (`summary.json`: step_adjustments),
# which the 4 cm margins leave room for.
# Run: drake-dcm simulate diagrams/stairs.yaml --out out/stairs   (add --no-mpc for the baseline)
name: stairs
robot:
  nominal_com_height: 0.85
plan:
  walk: null  # the default plan is a walk
  footsteps:
    initial_left: {side: left, x: 0.0, y: 0.125, z: 0.0}
    initial_right: {side: right, x: 0.0, y: -0.125, z: 0.0}
    initial_double_support_duration: 1.0
    steps:
      - {side: left, x: 0.25, y: 0.125, z: 0.0}
      - {side: right, x: 0.50, y: -0.125, z: 0.0}
      - {side: left, x: 0.85, y: 0.125, z: 0.1}
      - {side: right, x: 1.10, y: -0.125, z: 0.1}
      - {side: left, x: 1.45, y: 0.125, z: 0.2}
      - {side: right, x: 1.70, y: -0.125, z: 0.2}
      - {side: left, x: 2.05, y: 0.125, z: 0.1}
      - {side: right, x: 2.30, y: -0.125, z: 0.1}
      - {side: left, x: 2.65, y: 0.125, z: 0.0}
      - {side: right, x: 2.65, y: -0.125, z: 0.0}
    step_durations: [1.5, 1.5, 1.5, 1.5, 1.5, 1.5, 1.5, 1.5, 1.5, 1.5]
    double_support_durations: [0.45, 0.45, 0.45, 0.45, 0.45, 0.45, 0.45, 0.45, 0.45, 0.45]
plant:
  terrain:  # tread 1 and tread 3 are one box; tread 2 sits on top of it
    - {center: [1.575, 0.0, 0.05], size: [1.8, 1.2, 0.1]}
    - {center: [1.575, 0.0, 0.15], size: [0.6, 1.2, 0.1]}
reference:
  com_height: 0.85
  cop:
    cop_inward_offset: 0.02
mpc:
  enabled: true
  num_steps: 2
  num_segments: 5
  weights_preset: simulation
