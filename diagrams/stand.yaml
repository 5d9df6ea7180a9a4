# Stand still for 10 s on the nominal posture: CoM xy drift must stay < 5 mm.
# Run: drake-dcm simulate diagrams/stand.yaml --out out/stand
name: stand
plan:
  walk: null  # the default plan is a walk
  footsteps:
    initial_double_support_duration: 10.0
reference:
  com_height: 0.925
run:
  duration: 10.0
mpc:
  enabled: false  # fixed footsteps; the MPC scenarios are fig7-fig10
