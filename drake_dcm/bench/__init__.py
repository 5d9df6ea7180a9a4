"""Benchmarks behind `drake-dcm bench`: wall times on the current machine, not tests and not
part of the controllers (`mpc`: MPC solve times against SCIP and Gurobi; `robot`: the WBC
tick and the closed loop's real-time factor)."""
