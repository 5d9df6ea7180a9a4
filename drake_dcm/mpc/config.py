"""DCM-MPC configuration: eq. 20 weights (Table I presets), horizon, rotation, solver."""

from __future__ import annotations

import dataclasses as dc
import importlib.util
import math

from drake_dcm.reachability import ReachabilityConfig
from drake_dcm.validation import ConfigError, check_choice, check_range
from drake_dcm.yaml_input import show


@dc.dataclass
class MpcWeights:
    """Weights of eq. 20 (each term carries a factor 1/2).

    F: final DCM position (m) and final DCM velocity divided by b (m), the
       selection S_f of section IV.D. R: DCM accelerations. Q: VRP from the DCM
       (eq. 9) against the VRP from the steps (eq. 19). D: DCM velocities (our
       reading of the paper's damping term). T: step x, y against the plan.
       V: step yaw against the plan.
    """

    D: float = 1e-4
    F: float = 1e7
    Q: float = 2.0
    R: float = 5e-4
    T: float = 3.5
    V: float = 2.5

    def validate(self, name: str = "mpc.weights") -> None:
        for field in ("D", "F", "Q", "R", "T", "V"):
            check_range(f"{name}.{field}", getattr(self, field), 0.0, 1e12, unit="")
        # R and V are the only weights on the DCM accelerations and the step yaws
        for field in ("R", "V"):
            check_range(f"{name}.{field}", getattr(self, field), 0.0, 1e12, lo_open=True)


#: The package each reference solver needs (both come with `pip install drake_dcm[reference]`).
SOLVER_PACKAGES = {"scip": "pyscipopt", "gurobi": "gurobipy"}


def solver_installed(solver: str) -> bool:
    """Whether the package of reference solver `solver` can be imported (not importing it)."""
    return importlib.util.find_spec(SOLVER_PACKAGES[solver]) is not None


#: Table I of the paper.
WEIGHT_PRESETS = {
    "plan": MpcWeights(D=1e-4, F=1e6, Q=2.0, R=5e-4, T=3.5, V=100.0),
    "simulation": MpcWeights(D=1e-4, F=1e7, Q=2.0, R=5e-4, T=3.5, V=2.5),
}


@dc.dataclass
class MpcConfig:
    """The DCM-MPC problem and solver.

    `weights_preset` picks a row of Table I ("plan" or "simulation"); entries
    of `weights` that are not None override it. `num_steps` is m, the number
    of footsteps optimised; `num_segments` is L of eqs. 22-23, spread over
    [nominal - yaw_range, nominal + yaw_range] of each step's yaw.

    `solver` is "exact" (our global branch and bound on Drake's Clarabel, the
    default) or a reference solver, "scip" or "gurobi" (the `reference` extra).
    Drake's MixedIntegerBranchAndBound is not offered: its gap tolerances are
    fixed at 1e-2 in the Python bindings, and on this program it returned
    answers 5% above the optimum.
    """

    enabled: bool = True
    num_steps: int = 2
    num_segments: int = 5
    dt: float = 0.05
    update_period: float = 0.05
    freeze_time: float = 0.05
    yaw_range: float = 0.3
    weights_preset: str = "simulation"
    weights: dict[str, float] = dc.field(default_factory=dict)
    reachability: ReachabilityConfig = dc.field(default_factory=ReachabilityConfig)
    solver: str = "exact"
    rel_gap: float = 1e-8
    time_limit: float = 1.0
    force_failure: bool = False  # test only: every solve fails, to exercise the fallback

    def validate(self, name: str = "mpc") -> None:
        if int(self.num_steps) != self.num_steps or not 0 <= self.num_steps <= 12:
            raise ConfigError(f"{name}.num_steps = {self.num_steps}: must be an integer in [0, 12]")
        if int(self.num_segments) != self.num_segments or not 1 <= self.num_segments <= 32:
            raise ConfigError(
                f"{name}.num_segments = {self.num_segments}: must be an integer in [1, 32]"
            )
        check_range(f"{name}.dt", self.dt, 1e-3, 0.5, unit="s")
        check_range(f"{name}.update_period", self.update_period, 0.0, 1.0, lo_open=True, unit="s")
        check_range(f"{name}.freeze_time", self.freeze_time, 0.0, 1.0, unit="s")
        check_range(f"{name}.yaw_range", self.yaw_range, 0.0, math.pi / 2, lo_open=True,
                    unit="rad")
        check_choice(f"{name}.weights_preset", self.weights_preset, list(WEIGHT_PRESETS))
        known = {f.name for f in dc.fields(MpcWeights)}
        for key in self.weights:
            if key not in known:
                raise ConfigError(f"{name}.weights[{show(key)}]: unknown weight, must be one of "
                                  f"{sorted(known)}")
        self.resolved_weights().validate(f"{name}.weights")
        self.reachability.validate(f"{name}.reachability")
        check_choice(f"{name}.solver", self.solver, ["exact", *SOLVER_PACKAGES])
        if self.solver != "exact" and not solver_installed(self.solver):
            raise ConfigError(f"{name}.solver = {self.solver!r}: needs the package "
                              f"{SOLVER_PACKAGES[self.solver]}, which is not installed: pip "
                              "install drake_dcm[reference], or use solver: exact")
        check_range(f"{name}.rel_gap", self.rel_gap, 0.0, 0.1, lo_open=True)
        check_range(f"{name}.time_limit", self.time_limit, 0.0, 3600.0, lo_open=True, unit="s")

    def resolved_weights(self) -> MpcWeights:
        """The preset with the overrides of `weights` applied."""
        return dc.replace(WEIGHT_PRESETS[self.weights_preset], **self.weights)
