"""Whole-body control: kinematics bundle, inverse-dynamics QP, task laws, swing and contacts."""
