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
class MpcTimingConfig:
    """Step timing adaptation: the MPC also chooses when the current swing lands.

    Candidates for the current step's single support run on a `grid` (s) down
    from the nominal duration to `min_single_support` (s); with `adapt_next`
    the next step's single support is chosen from the same grid too. A
    candidate whose touchdown is less than `min_remaining` (s) after the
    update is infeasible. `weight` is the cost per s^2 of deviation from the
    nominal single supports (and double supports), added to the eq. 20
    objective. With `adapt_double_support`, an update in a double support
    also chooses when it ends (when the next step lifts off): its duration
    runs on the same grid from `max_double_support` (s) down to
    `min_double_support` (s), so the next foot can lift earlier or wait while
    the CoP brings the DCM back. `trailing_reach` (m, 0: off): a double support
    lasts longer than nominal only while the CoM, at its measured velocity,
    stays that close (horizontally) to the sole that lifts next, so that the
    trailing knee stays short of full extension (`drake_dcm.mpc.timing`; needs
    the WBC's kinematics input).
    Off (`enabled: false`), the MPC is unchanged.
    """

    enabled: bool = False
    min_single_support: float = 0.5
    grid: float = 0.05
    weight: float = 0.5
    adapt_next: bool = False
    min_remaining: float = 0.15
    adapt_double_support: bool = False
    min_double_support: float = 0.1
    max_double_support: float = 1.0
    trailing_reach: float = 0.0

    def validate(self, name: str = "mpc.timing") -> None:
        check_range(f"{name}.min_single_support", self.min_single_support, 0.0, 10.0,
                    lo_open=True, unit="s")
        check_range(f"{name}.grid", self.grid, 0.0, 1.0, lo_open=True, unit="s")
        check_range(f"{name}.weight", self.weight, 0.0, 1e9, unit="1/s^2")
        check_range(f"{name}.min_remaining", self.min_remaining, 0.0, 10.0, unit="s")
        check_range(f"{name}.min_double_support", self.min_double_support, 0.0, 10.0,
                    lo_open=True, unit="s")
        check_range(f"{name}.max_double_support", self.max_double_support,
                    self.min_double_support, 10.0, unit="s")
        check_range(f"{name}.trailing_reach", self.trailing_reach, 0.0, 2.0, unit="m")


@dc.dataclass
class FeasibilityConfig:
    """Constraints beyond the paper's eqs. 21-23; all off by default (the paper's form).

    cop_constraints: the planned VRP of eq. 9 (the CoP, with zero angular
    momentum rate) stays inside the support polygon at every sample, shrunk by
    `cop_margin` (m) on every side, as exact penalties of `cop_penalty` per
    metre of excess per sample and edge (see `mpc.feasibility`).
    double_support_hull: in a double support on feet that are already placed,
    the VRP may lie anywhere in the convex hull of both soles (shrunk by
    `cop_margin`), not only in a sole-sized rectangle about the reference
    weight transfer (the default, which fixes how the weight shifts).
    step_cop_margin: the margin (m) of the decision steps' rows (their soles shrunk
    to fit every yaw in range are already small); None: `cop_margin`.
    swing_reach: the swinging step lands where the swing foot can stop in the
    single support left, from its measured horizontal position and velocity,
    with at most `swing_max_acc` (m/s^2) per axis.
    sole_size: [length, width] (m) of the sole rectangle centred on the sole
    frame; empty takes it from the robot's sole contact points.
    """

    cop_constraints: bool = False
    cop_margin: float = 0.01
    cop_penalty: float = 1e3
    double_support_hull: bool = False
    step_cop_margin: float | None = None
    swing_reach: bool = False
    swing_max_acc: float = 10.0
    sole_size: list[float] = dc.field(default_factory=list)

    @property
    def enabled(self) -> bool:
        return self.cop_constraints or self.swing_reach

    def validate(self, name: str = "mpc.feasibility") -> None:
        check_range(f"{name}.cop_margin", self.cop_margin, 0.0, 0.05, unit="m")
        check_range(f"{name}.cop_penalty", self.cop_penalty, 0.0, 1e8, lo_open=True)
        if self.step_cop_margin is not None:
            check_range(f"{name}.step_cop_margin", self.step_cop_margin, 0.0, 0.05, unit="m")
        check_range(f"{name}.swing_max_acc", self.swing_max_acc, 0.0, 100.0, lo_open=True,
                    unit="m/s^2")
        if self.sole_size:
            if len(self.sole_size) != 2:
                raise ConfigError(f"{name}.sole_size = {self.sole_size}: must be [length, width] "
                                  "(m) or empty")
            check_range(f"{name}.sole_size[0]", self.sole_size[0], 2 * self.cop_margin, 1.0,
                        lo_open=True, unit="m")
            check_range(f"{name}.sole_size[1]", self.sole_size[1], 2 * self.cop_margin, 1.0,
                        lo_open=True, unit="m")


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

    `feasibility` adds the CoP and swing-reach constraints (`FeasibilityConfig`).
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
    timing: MpcTimingConfig = dc.field(default_factory=MpcTimingConfig)
    feasibility: FeasibilityConfig = dc.field(default_factory=FeasibilityConfig)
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
        self.timing.validate(f"{name}.timing")
        self.feasibility.validate(f"{name}.feasibility")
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
