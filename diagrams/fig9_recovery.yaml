# Fig. 9 gait and push (six 1.5 s steps, 0.45 s double support, 0.2 m; 200 N lateral on the torso for
# 0.1 s midway through the third step) with the push-recovery features on, m = 2: the MPC also
# chooses when the current swing lands (0.05 s grid down to 0.5 s of single support) and, in a
# double support, when the next foot lifts (0.1-1.0 s of double support, longer than nominal only
# while the CoM stays within 0.3 m of the trailing sole: further, the trailing knee is straight by
# lift-off), the planned
# CoP stays 2 cm inside the placed soles (in a double support on placed feet, inside the hull of
# both; 1 cm inside the future steps' soles), the swinging step stays within what the swing foot can reach
# (10 m/s^2), and steps may come as close as 0.17 m beside the stance foot (the feet's collision
# spheres then keep 1 cm apart; tests/test_mpc_cop.py checks it on the plant's collision geometry).
# The step weight T is 20 (Table I: 3.5): the unpushed steps then stay near their nominal width
# (the paper's weights narrow them by 2 cm, which costs a late lateral push the sole's edge:
# with T = 3.5 or 8 a +y 450 N push at phase 0.9 falls, with 20 it does not).
# The timing weight is 20 per s^2 (the solver's default 0.5): with 0.5 the walk at Fig. 7's pace
# (0.35 m, 1.0 s steps) runs ahead of its plan by 0.05 s a step without any push (the DCM's
# tracking error makes a shorter phase a little cheaper), so a push at a planned phase finds the
# robot elsewhere in its cycle (400 N forward at phase 0.9 then falls where fixed steps walk
# through). With 20 the unpushed walk keeps its timing, and a push still shortens a swing
# (by 0.28 s after +y 450 N at mid swing).
# The whole-body controller's angular momentum strategy is on: where no step can catch the CMP
# (away from the swinging foot, or in double support) it may leave the soles by up to 5 cm
# through the angular momentum rate (up to 6 N m s and 0.4 rad of torso tilt), the momentum
# tasks then weighted 36x (gain 6) over the torso, pelvis and posture tasks. A swinging leg's
# posture weight is 0.1 (the legs' default 1e-3): at a straight knee the leg's Jacobian loses the
# direction along the leg, and with 1e-3 nothing in the QP bends it again, so a trailing leg
# stretched straight by lift-off swings stiff-kneed and its foot drags.
# Run: drake-dcm simulate diagrams/fig9_recovery.yaml --out out/fig9_recovery   (edit push: to probe)
name: fig9_recovery
robot:
  reachability: {x_min: -0.2, x_max: 0.4, y_min: 0.17, y_max: 0.35, yaw_min: -0.4, yaw_max: 0.4}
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
  weights: {T: 20.0}  # step tracking: less inward drift of the unpushed steps (Table I: 3.5)
  reachability: {x_min: -0.2, x_max: 0.4, y_min: 0.17, y_max: 0.35, yaw_min: -0.4, yaw_max: 0.4}
  timing:
    enabled: true
    min_single_support: 0.5
    grid: 0.05
    weight: 20.0  # per s^2 of timing change (header)
    adapt_next: false
    min_remaining: 0.15
    adapt_double_support: true
    min_double_support: 0.1
    max_double_support: 1.0
    trailing_reach: 0.3
  feasibility:
    cop_constraints: true
    cop_margin: 0.02
    step_cop_margin: 0.01  # the future steps' yaw-robust soles: 2 cm would leave 4 cm of width
    double_support_hull: true
    swing_reach: true
    swing_max_acc: 10.0
control:
  wbc: {cmp_max_offset: 0.05, cmp_max_momentum: 6.0, cmp_max_lean: 0.4, cmp_momentum_gain: 6.0,
        w_posture_swing_leg: 0.1}
push:
  force: [0.0, 200.0, 0.0]  # N, world frame (+x forward, +y left)
  step: 3        # the third step (its left foot swings)
  phase: 0.5     # midway through its single support
  duration: 0.1
  body: torso
