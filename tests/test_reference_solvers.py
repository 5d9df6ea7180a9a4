"""Tests for the SCIP / Gurobi solvers (`drake_dcm.mpc.reference_solvers`) and the check of
which are usable (`drake_dcm.bench.reference_checks`).

Ground truth for the random mixed-integer SOCPs is exhaustive enumeration: every
binary assignment is fixed and the remaining continuous SOCP solved by Drake's
Clarabel; the smallest objective is the global optimum.
"""

from __future__ import annotations

import itertools
import sys
from dataclasses import dataclass, field

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydrake.solvers import (
    ClarabelSolver,
    MathematicalProgram,
    MixedIntegerBranchAndBound,
    SolverOptions,
)

from drake_dcm.bench.reference_checks import available_reference_solvers
from drake_dcm.mpc.reference_solvers import (
    ReferenceResult,
    extract_conic_form,
    solve_with_gurobi,
    solve_with_scip,
)

REL_TOL = 1e-6  # objective agreement, relative (with a 1e-6 absolute floor)
FEAS_TOL = 1e-6  # constraint satisfaction checked with Drake

# ---------------------------------------------------------------------------
# Random instances
# ---------------------------------------------------------------------------


@dataclass
class Instance:
    """A random feasible, bounded mixed-integer SOCP over z = [x; b]."""

    nx: int
    nb: int
    Q: np.ndarray  # quadratic cost on z (PSD)
    q: np.ndarray  # linear part of the quadratic cost
    q0: float  # its constant
    a: np.ndarray  # separate LinearCost on z
    a0: float
    A: np.ndarray  # lo <= A z <= hi
    lo: np.ndarray
    hi: np.ndarray
    E: np.ndarray  # E x = e (continuous only)
    e: np.ndarray
    box: float  # |x_i| <= box
    cones: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    rcones: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    direct_cone: bool = False  # x_0 >= ||(x_1, x_2)|| added on the variables themselves


def random_instance(
    seed: int,
    nx: int = 5,
    nb: int = 5,
    ncones: int = 2,
    nrcones: int = 1,
) -> Instance:
    """A random instance that is feasible at a hidden point z0 (so never empty)."""
    rng = np.random.default_rng(seed)
    n = nx + nb
    x0 = rng.uniform(-1.0, 1.0, nx)
    direct = nx >= 3 and rng.random() < 0.5
    if direct:
        x0[0] = np.linalg.norm(x0[1:3]) + rng.uniform(0.05, 0.5)
    b0 = rng.integers(0, 2, nb).astype(float)
    z0 = np.concatenate([x0, b0])

    G = rng.normal(size=(n, n))
    Q = G.T @ G / n + np.diag(np.r_[np.full(nx, 0.1), np.zeros(nb)])
    q = rng.normal(size=n) * 2.0
    a = rng.normal(size=n)

    m = nb + 2
    A = rng.normal(size=(m, n))
    Az0 = A @ z0
    hi = Az0 + rng.uniform(0.5, 2.0, m)
    lo = np.where(rng.random(m) < 0.3, Az0 - rng.uniform(0.5, 2.0, m), -np.inf)

    E = rng.normal(size=(1, nx))
    e = E @ x0

    cones = []
    for k in range(ncones):
        d = int(rng.integers(3, 5))
        C = rng.normal(size=(d, n))
        if k == 0:
            C[0] = 0.0  # constant radius (a "reachability circle")
        dvec = rng.normal(size=d)
        w = C @ z0 + dvec
        dvec[0] += np.linalg.norm(w[1:]) - w[0] + rng.uniform(0.05, 0.5)
        cones.append((C, dvec))
    rcones = []
    for _ in range(nrcones):
        d = int(rng.integers(3, 5))
        C = rng.normal(size=(d, n))
        dvec = rng.normal(size=d)
        w = C @ z0 + dvec
        r = np.linalg.norm(w[2:]) + rng.uniform(0.05, 0.5)
        dvec[0] += r - w[0]
        dvec[1] += r - w[1]
        rcones.append((C, dvec))
    return Instance(
        nx,
        nb,
        Q,
        q,
        float(rng.normal()),
        a,
        float(rng.normal()),
        A,
        lo,
        hi,
        E,
        e,
        5.0,
        cones,
        rcones,
        direct,
    )


def build_program(inst: Instance, fixed_b: np.ndarray | None = None) -> MathematicalProgram:
    """The instance as a Drake program, from matrices only.

    With `fixed_b`, the binaries become continuous variables fixed to those
    values (a continuous SOCP Clarabel can solve).
    """
    prog = MathematicalProgram()
    x = prog.NewContinuousVariables(inst.nx, "x")
    if fixed_b is None:
        b = prog.NewBinaryVariables(inst.nb, "b")
    else:
        b = prog.NewContinuousVariables(inst.nb, "b")
        prog.AddBoundingBoxConstraint(fixed_b, fixed_b, b)
    z = np.concatenate([x, b])
    prog.AddQuadraticCost(inst.Q, inst.q, inst.q0, z, is_convex=True)
    prog.AddLinearCost(inst.a, inst.a0, z)
    prog.AddLinearConstraint(inst.A, inst.lo, inst.hi, z)
    prog.AddLinearEqualityConstraint(inst.E, inst.e, x)
    prog.AddBoundingBoxConstraint(-inst.box, inst.box, x)
    for C, d in inst.cones:
        prog.AddLorentzConeConstraint(C, d, z)
    for C, d in inst.rcones:
        prog.AddRotatedLorentzConeConstraint(C, d, z)
    if inst.direct_cone:
        prog.AddLorentzConeConstraint(x[:3])
    return prog


def _clarabel_options() -> SolverOptions:
    opts = SolverOptions()
    sid = ClarabelSolver().solver_id()
    for name in ("tol_gap_abs", "tol_gap_rel", "tol_feas"):
        opts.SetOption(sid, name, 1e-10)
    return opts


def enumerate_optimum(inst: Instance) -> tuple[float, np.ndarray | None]:
    """Global optimum by enumerating all 2^nb binary assignments with Clarabel."""
    solver, opts = ClarabelSolver(), _clarabel_options()
    best, best_x = np.inf, None
    for bits in itertools.product((0.0, 1.0), repeat=inst.nb):
        prog = build_program(inst, np.array(bits))
        res = solver.Solve(prog, None, opts)
        if res.is_success() and res.get_optimal_cost() < best:
            best, best_x = res.get_optimal_cost(), res.GetSolution(prog.decision_variables())
    return best, best_x


def assert_certified(prog: MathematicalProgram, res: ReferenceResult, ref_obj: float) -> None:
    """Objective matches `ref_obj`, x satisfies every constraint and integrality."""
    assert res.status == "optimal", res
    assert res.objective == pytest.approx(ref_obj, rel=REL_TOL, abs=REL_TOL)
    assert prog.CheckSatisfied(prog.GetAllConstraints(), res.x, FEAS_TOL)
    xb = res.x[np.array([v.get_type().name == "BINARY" for v in prog.decision_variables()])]
    np.testing.assert_allclose(xb, np.round(xb), atol=1e-6)
    drake_cost = sum(float(prog.EvalBinding(c, res.x)[0]) for c in prog.GetAllCosts())
    assert res.objective == pytest.approx(drake_cost, rel=1e-12, abs=1e-12)
    assert res.gap <= 1e-6
    assert res.solve_ms >= 0.0 and res.build_ms > 0.0


def _gurobi_or_skip(res: ReferenceResult) -> None:
    if res.status == "license_limit":
        pytest.skip("Gurobi's size-limited licence refused the model")
    if res.status == "unavailable":
        pytest.skip("no Gurobi licence")


# ---------------------------------------------------------------------------
# Global optimality against enumeration
# ---------------------------------------------------------------------------

FIXED_SEEDS = list(range(8))


@pytest.fixture(scope="module")
def enumerated() -> dict[int, tuple[Instance, float]]:
    out = {}
    for seed in FIXED_SEEDS:
        inst = random_instance(seed, nx=5, nb=6, ncones=2, nrcones=1)
        obj, _ = enumerate_optimum(inst)
        assert np.isfinite(obj)  # constructed feasible
        out[seed] = (inst, obj)
    return out


@pytest.mark.parametrize("seed", FIXED_SEEDS)
def test_scip_matches_enumeration(enumerated, seed):
    inst, obj = enumerated[seed]
    prog = build_program(inst)
    assert_certified(prog, solve_with_scip(prog), obj)


@pytest.mark.parametrize("seed", FIXED_SEEDS)
def test_gurobi_matches_enumeration(enumerated, seed):
    pytest.importorskip("gurobipy")
    inst, obj = enumerated[seed]
    prog = build_program(inst)
    res = solve_with_gurobi(prog)
    _gurobi_or_skip(res)
    assert_certified(prog, res, obj)


@settings(
    max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
@given(
    seed=st.integers(0, 2**31 - 1),
    nx=st.integers(3, 6),
    nb=st.integers(1, 7),
    ncones=st.integers(0, 3),
    nrcones=st.integers(0, 2),
)
def test_random_instances_both_solvers(seed, nx, nb, ncones, nrcones):
    inst = random_instance(seed, nx=nx, nb=nb, ncones=ncones, nrcones=nrcones)
    obj, _ = enumerate_optimum(inst)
    prog = build_program(inst)
    assert_certified(prog, solve_with_scip(prog), obj)
    try:
        import gurobipy  # noqa: F401
    except ImportError:
        return
    res = solve_with_gurobi(prog)
    if res.status not in ("license_limit", "unavailable"):
        assert_certified(prog, res, obj)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("solve", ["scip", "gurobi"])
def test_badly_conditioned_cost(seed, solve):
    """Hessian eigenvalues from 1e-2 to 1e7 (as with the MPC's F = 1e7 weight)."""
    if solve == "gurobi":
        pytest.importorskip("gurobipy")
    inst = random_instance(seed, nx=5, nb=5, ncones=2, nrcones=1)
    rng = np.random.default_rng(seed)
    n = inst.nx + inst.nb
    U, _ = np.linalg.qr(rng.normal(size=(n, n)))
    inst.Q = U @ np.diag(np.logspace(-2, 7, n)) @ U.T
    inst.q = inst.q * 1e3
    obj, _ = enumerate_optimum(inst)
    prog = build_program(inst)
    res = solve_with_scip(prog) if solve == "scip" else solve_with_gurobi(prog)
    if solve == "gurobi":
        _gurobi_or_skip(res)
    assert_certified(prog, res, obj)


def test_cross_check_drake_branch_and_bound():
    inst = random_instance(123, nx=4, nb=5, ncones=2, nrcones=1)
    prog = build_program(inst)
    bnb = MixedIntegerBranchAndBound(prog, ClarabelSolver().solver_id())
    assert bnb.Solve().name == "kSolutionFound"
    ref = bnb.GetOptimalCost()
    res = solve_with_scip(prog)
    assert_certified(prog, res, ref)
    # And Drake's solution evaluates to the same cost as SCIP's objective.
    xb = bnb.GetSolution(prog.decision_variables())
    assert extract_conic_form(prog).cost(xb) == pytest.approx(res.objective, rel=REL_TOL)


# ---------------------------------------------------------------------------
# Objective terms, statuses, unsupported bindings
# ---------------------------------------------------------------------------


def _solvers():
    out = [pytest.param(solve_with_scip, id="scip")]
    out.append(pytest.param(solve_with_gurobi, id="gurobi"))
    return out


def _run(solve, prog):
    if solve is solve_with_gurobi:
        pytest.importorskip("gurobipy")
    res = solve(prog)
    if solve is solve_with_gurobi:
        _gurobi_or_skip(res)
    return res


@pytest.mark.parametrize("solve", _solvers())
def test_constant_and_linear_terms(solve):
    # min (x - 1)² + 3 y + 7 + 2 b  s.t. y >= -1 + b, 0 <= x <= 5, binary b.
    # Optimum: x = 1, b = 0, y = -1 -> 0 - 3 + 7 + 0 = 4.
    prog = MathematicalProgram()
    x = prog.NewContinuousVariables(2, "x")
    b = prog.NewBinaryVariables(1, "b")
    prog.AddQuadraticCost(np.array([[2.0]]), np.array([-2.0]), 1.0, x[:1])  # (x-1)²
    prog.AddLinearCost(np.array([3.0]), 5.0, x[1:])  # 3y + 5
    prog.AddLinearCost(np.array([2.0]), 2.0, b)  # 2b + 2
    prog.AddLinearConstraint(np.array([[1.0, -1.0]]), [-1.0], [np.inf], [x[1], b[0]])
    prog.AddBoundingBoxConstraint(0.0, 5.0, x[0])
    prog.AddBoundingBoxConstraint(-10.0, 10.0, x[1])
    res = _run(solve, prog)
    assert res.status == "optimal"
    assert res.objective == pytest.approx(4.0, abs=1e-7)
    # x is only as accurate as the objective allows: an epigraph feasibility
    # tolerance of 1e-8 (SCIP) lets x move ~sqrt(1e-8) along the parabola.
    np.testing.assert_allclose(res.x, [1.0, -1.0, 0.0], atol=1e-3)
    assert res.objective == pytest.approx(
        sum(float(prog.EvalBinding(c, res.x)[0]) for c in prog.GetAllCosts()), abs=1e-12
    )


@pytest.mark.parametrize("solve", _solvers())
def test_pure_linear_cost_with_constant_only(solve):
    # No quadratic: min x + y + 10 over the unit disc -> 10 - sqrt(2), at
    # x = y = -1/sqrt(2): the variables are free (no bounds), so this also
    # checks that they are not created with the solvers' default lb = 0.
    prog = MathematicalProgram()
    x = prog.NewContinuousVariables(2, "x")
    prog.AddLinearCost(np.array([1.0, 1.0]), 10.0, x)
    prog.AddLorentzConeConstraint(
        np.vstack([np.zeros((1, 2)), np.eye(2)]), np.array([1.0, 0.0, 0.0]), x
    )
    res = _run(solve, prog)
    assert res.status == "optimal"
    assert res.objective == pytest.approx(10.0 - np.sqrt(2.0), rel=1e-7)
    np.testing.assert_allclose(res.x, [-np.sqrt(0.5)] * 2, atol=1e-6)


@pytest.mark.parametrize("solve", _solvers())
def test_cone_rows_on_plain_variables_with_offsets(solve):
    # (t, x - 3, y + 4) in the cone with x = y = 0: min t = 5. Rows that are a
    # single variable but carry an offset must not be taken as that variable.
    prog = MathematicalProgram()
    t, x, y = prog.NewContinuousVariables(3, "v")
    prog.AddLinearCost(np.array([1.0]), 0.0, [t])
    prog.AddBoundingBoxConstraint(0.0, 0.0, [x, y])
    prog.AddLorentzConeConstraint(np.eye(3), np.array([0.0, -3.0, 4.0]), [t, x, y])
    res = _run(solve, prog)
    assert res.status == "optimal"
    assert res.objective == pytest.approx(5.0, rel=1e-7)


@pytest.mark.parametrize("solve", _solvers())
def test_rotated_cone(solve):
    # min t  s.t.  t * 1 >= x²,  x = 3  ->  t = 9 (rotated cone on (t, s, x), s = 1).
    prog = MathematicalProgram()
    t, s, x = prog.NewContinuousVariables(3, "v")
    prog.AddLinearCost(np.array([1.0]), 0.0, [t])
    prog.AddBoundingBoxConstraint(1.0, 1.0, s)
    prog.AddBoundingBoxConstraint(3.0, 3.0, x)
    prog.AddRotatedLorentzConeConstraint(np.eye(3), np.zeros(3), [t, s, x])
    res = _run(solve, prog)
    assert res.status == "optimal"
    assert res.objective == pytest.approx(9.0, rel=1e-7)


def _infeasible_program() -> MathematicalProgram:
    # ||(x, y)|| <= b with binary b, but x + y >= 1.5 (> sqrt(2)).
    prog = MathematicalProgram()
    x = prog.NewContinuousVariables(2, "x")
    b = prog.NewBinaryVariables(1, "b")
    prog.AddLorentzConeConstraint(
        np.vstack([[0.0, 0.0, 1.0], np.c_[np.eye(2), np.zeros(2)]]), np.zeros(3), np.r_[x, b]
    )
    prog.AddLinearConstraint(np.array([[1.0, 1.0]]), [1.5], [np.inf], x)
    prog.AddQuadraticCost(np.eye(2), np.zeros(2), 0.0, x)
    return prog


@pytest.mark.parametrize("solve", _solvers())
def test_unbounded(solve):
    # min -t + b with t >= |y|: t grows without bound.
    prog = MathematicalProgram()
    t, y = prog.NewContinuousVariables(2, "v")
    b = prog.NewBinaryVariables(1, "b")
    prog.AddLinearCost(np.array([-1.0, 1.0]), 0.0, [t, b[0]])
    prog.AddLorentzConeConstraint(np.eye(2), np.zeros(2), [t, y])
    res = _run(solve, prog)
    assert res.status == "unbounded"
    assert np.isnan(res.objective)


@pytest.mark.parametrize("solve", _solvers())
def test_negative_constant_radius_is_infeasible(solve):
    prog = MathematicalProgram()
    x = prog.NewContinuousVariables(2, "x")
    prog.AddLinearCost(np.ones(2), 0.0, x)
    prog.AddLorentzConeConstraint(
        np.vstack([np.zeros((1, 2)), np.eye(2)]), np.array([-0.5, 0.0, 0.0]), x
    )
    assert _run(solve, prog).status == "infeasible"


@pytest.mark.parametrize("solve", _solvers())
def test_infeasible(solve):
    res = _run(solve, _infeasible_program())
    assert res.status == "infeasible"
    assert np.isnan(res.objective) and np.all(np.isnan(res.x))


def _with_exponential_cone(prog, x):
    prog.AddExponentialConeConstraint(np.eye(3), np.zeros(3), x)


def _with_generic(prog, x):
    prog.AddConstraint(lambda v: [v[0] ** 3], [0.0], [1.0], x[:1])


def _with_psd(prog, x):
    prog.AddPositiveSemidefiniteConstraint(np.array([[x[0], x[1]], [x[1], x[2]]]))


def _with_l2norm_cost(prog, x):
    prog.AddL2NormCost(np.eye(3), np.zeros(3), x)


def _with_quadratic_constraint(prog, x):
    prog.AddQuadraticConstraint(np.eye(3), np.zeros(3), 0.0, 1.0, x)


@pytest.mark.parametrize(
    ("adder", "name"),
    [
        (_with_exponential_cone, "ExponentialConeConstraint"),
        (_with_generic, "PyFunctionConstraint"),
        (_with_psd, "PositiveSemidefiniteConstraint"),
        (_with_l2norm_cost, "L2NormCost"),
        (_with_quadratic_constraint, "QuadraticConstraint"),
    ],
)
@pytest.mark.parametrize("solve", _solvers())
def test_unsupported_binding_raises(solve, adder, name):
    prog = MathematicalProgram()
    x = prog.NewContinuousVariables(3, "x")
    prog.AddLinearCost(np.ones(3), 0.0, x)
    adder(prog, x)
    if solve is solve_with_gurobi:
        pytest.importorskip("gurobipy")
    with pytest.raises(NotImplementedError, match=name):
        solve(prog)


@pytest.mark.parametrize("solve", _solvers())
def test_time_limit_is_a_status(solve):
    prog = build_program(random_instance(100, nx=20, nb=10, ncones=5, nrcones=1))
    if solve is solve_with_gurobi:
        pytest.importorskip("gurobipy")
    res = solve(prog, time_limit_s=0.0)
    if res.status == "license_limit":
        pytest.skip("Gurobi's size-limited licence refused the model")
    assert res.status == "time_limit"
    assert res.gap > 0.0  # inf without an incumbent


def test_unavailable_when_package_missing(monkeypatch):
    monkeypatch.setitem(sys.modules, "pyscipopt", None)  # import now raises ImportError
    monkeypatch.setitem(sys.modules, "gurobipy", None)
    prog = _infeasible_program()
    for res in (solve_with_scip(prog), solve_with_gurobi(prog)):
        assert res.status == "unavailable"
        assert res.x.shape == (3,) and np.all(np.isnan(res.x))
    assert available_reference_solvers() == []


def test_available_reference_solvers_lists_scip():
    assert "scip" in available_reference_solvers()


def test_gurobi_license_limit_is_a_status():
    pytest.importorskip("gurobipy")
    # 300 variables with a quadratic cost: above the size-limited licence's 200.
    rng = np.random.default_rng(0)
    prog = MathematicalProgram()
    x = prog.NewContinuousVariables(300, "x")
    prog.AddQuadraticCost(np.eye(300), rng.normal(size=300), 0.0, x)
    prog.AddBoundingBoxConstraint(-1.0, 1.0, x)
    res = solve_with_gurobi(prog)
    if res.status == "optimal":
        pytest.skip("unrestricted Gurobi licence: no size limit to detect")
    assert res.status == "license_limit"
    assert np.all(np.isnan(res.x)) and np.isnan(res.objective)


def test_result_is_frozen():
    res = solve_with_scip(_infeasible_program())
    with pytest.raises(AttributeError):
        res.status = "optimal"  # type: ignore[misc]
    with pytest.raises(ValueError):
        res.x[0] = 1.0


def test_conic_form_reads_duplicated_and_rotated_bindings():
    # A binding that lists the same variable twice contributes both columns.
    prog = MathematicalProgram()
    x = prog.NewContinuousVariables(2, "x")
    prog.AddLinearConstraint(np.array([[1.0, 2.0, 3.0]]), [0.0], [1.0], [x[0], x[1], x[0]])
    prog.AddRotatedLorentzConeConstraint(np.eye(3), np.zeros(3), [x[0], x[1], x[0]])
    form = extract_conic_form(prog)
    np.testing.assert_allclose(form.A.toarray(), [[4.0, 2.0]])
    ((Ak, bk),) = form.cones
    # Rotated (z0, z1, z2) -> Lorentz (z0 + z1, z0 - z1, 2 z2).
    np.testing.assert_allclose(Ak.toarray(), [[1.0, 1.0], [1.0, -1.0], [2.0, 0.0]])
    np.testing.assert_allclose(bk, 0.0)
    # The converted cone accepts exactly the points Drake's rotated cone accepts.
    rot = prog.rotated_lorentz_cone_constraints()[0]
    rng = np.random.default_rng(1)
    for _ in range(200):
        v = rng.normal(size=2) * 2
        z = Ak @ v + bk
        ours = np.linalg.norm(z[1:]) <= z[0] + 1e-12
        assert ours == prog.CheckSatisfied(rot, v, 1e-12)
