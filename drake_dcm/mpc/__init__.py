"""Mixed-integer DCM model-predictive control."""
