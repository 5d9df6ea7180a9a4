"""SCIP and Gurobi as solvers of Drake mixed-integer SOCPs: the MPC's `solver: scip` and
`solver: gurobi` backends, and the independent references its own global solver is checked
against (`drake_dcm.bench.mpc`, `drake_dcm.bench.reference_checks`, the tests). A Drake
`MathematicalProgram` is read through its bindings' matrices only (never
through symbolic expressions) into a solver-neutral `ConicForm`:

    minimise    0.5 xᵀ Q x + cᵀ x + constant
    subject to  row_lb <= A x <= row_ub
                lb <= x <= ub,  x_i ∈ {0, 1} for binary i
                A_k x + b_k ∈ Lorentz cone  {z : z_0 >= ||z_1:||}  for every k

and that form is handed to SCIP (`pyscipopt`) or Gurobi (`gurobipy`). Both
packages are optional (`pip install drake_dcm[reference]`) and imported lazily.

Conventions: `x` vectors are always in the order of `prog.decision_variables()`;
`ReferenceResult.objective` is the program's cost evaluated at the returned `x`
(constant terms included), i.e. exactly what Drake reports for that `x`.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
from pydrake.solvers import (
    BoundingBoxConstraint,
    LinearConstraint,
    LinearCost,
    LinearEqualityConstraint,
    LorentzConeConstraint,
    MathematicalProgram,
    QuadraticCost,
    RotatedLorentzConeConstraint,
)
from pydrake.symbolic import Variable

from drake_dcm.validation import Choice

__all__ = [
    "ConicForm",
    "ReferenceResult",
    "ReferenceStatus",
    "extract_conic_form",
    "gurobi_environment",
    "solve_with_gurobi",
    "solve_with_scip",
    "to_gurobi_model",
    "to_scip_model",
]

class ReferenceStatus(Choice):
    """How a reference solve ended (`ReferenceResult.status`)."""

    OPTIMAL = "optimal"  # within the requested gap
    INFEASIBLE = "infeasible"
    UNBOUNDED = "unbounded"
    TIME_LIMIT = "time_limit"
    LICENSE_LIMIT = "license_limit"  # Gurobi's size-limited licence refused the model
    UNAVAILABLE = "unavailable"  # package not importable, or no Gurobi licence at all
    ERROR = "error"  # `ReferenceResult.message` says what failed

# Relative eigenvalue tolerance below which a slightly negative eigenvalue of
# the cost Hessian is treated as zero (the cost is then taken as convex).
_PSD_REL_TOL = 1e-10
# Eigenvalues below this fraction of the largest one are dropped from the
# SCIP objective factorisation (their contribution is below round-off).
_RANK_REL_TOL = 1e-14


@dataclass(frozen=True)
class ReferenceResult:
    """Outcome of one reference solve.

    Attributes:
        solver: ``"scip"`` or ``"gurobi"``.
        status: a `ReferenceStatus`.
        objective: the program's total cost at `x`, constants included (NaN
            when there is no solution).
        x: values in the order of ``prog.decision_variables()`` (NaN when
            there is no solution); read-only.
        solve_ms: time spent inside the solver's optimise call (solver-reported).
        build_ms: time to read the program and build the solver model.
        gap: the solver's final relative optimality gap (0 for a continuous
            program solved to optimality; inf when no solution was found).
        message: what failed, for status ``error`` (else empty).
    """

    solver: str
    status: ReferenceStatus
    objective: float
    x: np.ndarray
    solve_ms: float
    build_ms: float
    gap: float
    message: str = ""

    @property
    def ok(self) -> bool:
        """True when the solve finished with status ``optimal``."""
        return self.status == ReferenceStatus.OPTIMAL


@dataclass(frozen=True)
class ConicForm:
    """Solver-neutral matrix form of a mixed-integer SOCP (see module docstring).

    Attributes:
        num_vars: number of decision variables n.
        vtypes: per-variable type, ``"C"`` (continuous) or ``"B"`` (binary).
        lb, ub: variable bounds (±inf allowed); binaries are clipped to [0, 1].
        Q: symmetric n×n Hessian of the cost, ``0.5 xᵀ Q x``.
        c: linear cost coefficients.
        constant: constant cost term.
        A: sparse linear-constraint matrix (CSR), one row per finite row.
        row_lb, row_ub: row bounds (±inf allowed).
        cones: tuple of ``(A_k, b_k)``: ``A_k x + b_k`` lies in the Lorentz
            cone (first entry >= norm of the rest). Rotated cones are stored
            already converted to this form.
    """

    num_vars: int
    vtypes: tuple[str, ...]
    lb: np.ndarray
    ub: np.ndarray
    Q: np.ndarray
    c: np.ndarray
    constant: float
    A: sp.csr_matrix
    row_lb: np.ndarray
    row_ub: np.ndarray
    cones: tuple[tuple[sp.csr_matrix, np.ndarray], ...]

    def cost(self, x: np.ndarray) -> float:
        """Total cost ``0.5 xᵀQx + cᵀx + constant`` at `x`."""
        x = np.asarray(x, dtype=float)
        return float(0.5 * x @ (self.Q @ x) + self.c @ x + self.constant)


# ---------------------------------------------------------------------------
# Reading the Drake program
# ---------------------------------------------------------------------------

_VTYPE = {
    Variable.Type.CONTINUOUS: "C",
    Variable.Type.BINARY: "B",
}


def _binding_indices(prog: MathematicalProgram, binding: Any) -> np.ndarray:
    """Indices into ``prog.decision_variables()`` of a binding's variables."""
    try:
        return np.asarray(prog.FindDecisionVariableIndices(binding.variables()), dtype=int)
    except RuntimeError as err:  # variable not owned by the program
        raise ValueError(f"binding {binding} uses a variable not in the program: {err}") from err


def _lift(M: Any, idx: np.ndarray, n: int) -> sp.coo_matrix:
    """Map the columns of `M` (binding-local) onto the program's n variables."""
    Mc = sp.coo_matrix(M)
    return sp.coo_matrix((Mc.data, (Mc.row, idx[Mc.col])), shape=(Mc.shape[0], n))


def extract_conic_form(prog: MathematicalProgram) -> ConicForm:
    """Read `prog` into a `ConicForm` through its bindings' matrices.

    Supported: continuous and binary variables (Drake has no integer ones); `QuadraticCost`,
    `LinearCost`; `LinearConstraint`, `LinearEqualityConstraint`,
    `BoundingBoxConstraint`, `LorentzConeConstraint`,
    `RotatedLorentzConeConstraint`.

    Raises:
        NotImplementedError: for any other cost or constraint type (the
            message names it), or another variable type.
    """
    variables = prog.decision_variables()
    n = len(variables)
    vtypes = []
    for v in variables:
        t = v.get_type()
        if t not in _VTYPE:
            raise NotImplementedError(f"decision variable {v} has unsupported type {t}")
        vtypes.append(_VTYPE[t])
    lb = np.full(n, -np.inf)
    ub = np.full(n, np.inf)
    for i, t in enumerate(vtypes):
        if t == "B":
            lb[i], ub[i] = 0.0, 1.0

    # Costs.
    Q = np.zeros((n, n))
    c = np.zeros(n)
    constant = 0.0
    for binding in prog.GetAllCosts():
        ev = binding.evaluator()
        idx = _binding_indices(prog, binding)
        if type(ev) is QuadraticCost:
            Qb = np.asarray(ev.Q(), dtype=float)
            np.add.at(Q, (idx[:, None], idx[None, :]), 0.5 * (Qb + Qb.T))
            np.add.at(c, idx, np.asarray(ev.b(), dtype=float))
            constant += float(ev.c())
        elif type(ev) is LinearCost:
            np.add.at(c, idx, np.asarray(ev.a(), dtype=float))
            constant += float(ev.b())
        else:
            raise NotImplementedError(
                f"reference solvers do not support cost type {type(ev).__name__}"
            )
    Q = 0.5 * (Q + Q.T)

    # Constraints.
    rows: list[sp.coo_matrix] = []
    row_lb: list[np.ndarray] = []
    row_ub: list[np.ndarray] = []
    cones: list[tuple[sp.csr_matrix, np.ndarray]] = []
    for binding in prog.GetAllConstraints():
        ev = binding.evaluator()
        idx = _binding_indices(prog, binding)
        kind = type(ev)
        if kind is BoundingBoxConstraint:
            blo = np.asarray(ev.lower_bound(), dtype=float)
            bhi = np.asarray(ev.upper_bound(), dtype=float)
            for j, i in enumerate(idx):
                lb[i] = max(lb[i], blo[j])
                ub[i] = min(ub[i], bhi[j])
        elif kind is LinearConstraint or kind is LinearEqualityConstraint:
            lo = np.asarray(ev.lower_bound(), dtype=float)
            hi = np.asarray(ev.upper_bound(), dtype=float)
            keep = np.isfinite(lo) | np.isfinite(hi)
            if keep.any():
                rows.append(_lift(ev.get_sparse_A(), idx, n).tocsr()[keep])
                row_lb.append(lo[keep])
                row_ub.append(hi[keep])
        elif kind is LorentzConeConstraint:
            cones.append((_lift(ev.A(), idx, n).tocsr(), np.asarray(ev.b(), dtype=float).copy()))
        elif kind is RotatedLorentzConeConstraint:
            # z0 z1 >= ||z2:||², z0, z1 >= 0  <=>  ||(z0 - z1, 2 z2:)|| <= z0 + z1.
            Ar = _lift(ev.A(), idx, n).tocsr()
            br = np.asarray(ev.b(), dtype=float)
            T = np.zeros((Ar.shape[0], Ar.shape[0]))
            T[0, 0] = T[0, 1] = 1.0
            T[1, 0], T[1, 1] = 1.0, -1.0
            T[2:, 2:] = 2.0 * np.eye(Ar.shape[0] - 2)
            cones.append((sp.csr_matrix(T) @ Ar, T @ br))
        else:
            raise NotImplementedError(
                f"reference solvers do not support constraint type {kind.__name__}"
            )

    if rows:
        A = sp.vstack(rows, format="csr")
        A.sum_duplicates()
        rlb, rub = np.concatenate(row_lb), np.concatenate(row_ub)
    else:
        A = sp.csr_matrix((0, n))
        rlb, rub = np.zeros(0), np.zeros(0)
    for Ak, _ in cones:
        Ak.sum_duplicates()
    return ConicForm(
        num_vars=n,
        vtypes=tuple(vtypes),
        lb=lb,
        ub=ub,
        Q=Q,
        c=c,
        constant=constant,
        A=A,
        row_lb=rlb,
        row_ub=rub,
        cones=tuple(cones),
    )


def _factor_psd(Q: np.ndarray) -> np.ndarray | None:
    """Return L (n×r) with ``Q ≈ L Lᵀ`` if Q is PSD within tolerance, else None."""
    if not Q.any():
        return np.zeros((Q.shape[0], 0))
    w, V = np.linalg.eigh(Q)
    scale = max(float(np.max(np.abs(w))), 1e-300)
    if w[0] < -_PSD_REL_TOL * scale:
        return None
    keep = w > _RANK_REL_TOL * scale
    return V[:, keep] * np.sqrt(w[keep])


def _row_terms(M: sp.csr_matrix, i: int) -> tuple[np.ndarray, np.ndarray]:
    """Column indices and values of row i of a CSR matrix (zeros dropped)."""
    s, e = M.indptr[i], M.indptr[i + 1]
    cols, vals = M.indices[s:e], M.data[s:e]
    nz = vals != 0.0
    return cols[nz], vals[nz]


def _result(
    solver: str,
    status: ReferenceStatus,
    form: ConicForm | None,
    n: int,
    x: np.ndarray | None = None,
    solve_ms: float = 0.0,
    build_ms: float = 0.0,
    gap: float = np.inf,
    message: str = "",
) -> ReferenceResult:
    if x is None:
        xv = np.full(n, np.nan)
        obj = np.nan
    else:
        xv = np.asarray(x, dtype=float).copy()
        obj = form.cost(xv) if form is not None else np.nan
    xv.flags.writeable = False
    return ReferenceResult(
        solver, status, float(obj), xv, float(solve_ms), float(build_ms), float(gap), message
    )


# ---------------------------------------------------------------------------
# SCIP
# ---------------------------------------------------------------------------


def to_scip_model(
    form: ConicForm,
    *,
    rel_gap: float = 1e-9,
    abs_gap: float = 1e-9,
    time_limit_s: float = 60.0,
    feas_tol: float = 1e-8,
    seed: int = 0,
    params: Mapping[str, Any] | None = None,
) -> tuple[Any, list[Any]]:
    """Build a `pyscipopt.Model` for `form`; returns ``(model, x_vars)``.

    Each cone ``A_k x + b_k`` gets auxiliary variables ``t >= 0`` and ``u``
    tied to it by linear equalities and the convex constraint
    ``sqrt(sum u_i²) <= t``, which SCIP's SOC handler detects. A convex cost
    ``0.5 xᵀQx`` is written as ``y = Lᵀx`` with ``Q = L Lᵀ`` and the epigraph
    ``0.5 ||y||² <= s`` (well scaled even with weights of 1e7); a non-convex
    one as ``0.5 xᵀQx <= s`` (SCIP then branches spatially, still globally).
    `params` (SCIP parameter name -> value) is applied last.
    """
    from pyscipopt import Model, quicksum, sqrt

    m = Model("drake_reference")
    m.hideOutput()
    m.setParam("limits/gap", rel_gap)
    m.setParam("limits/absgap", abs_gap)
    m.setParam("limits/time", max(time_limit_s, 0.0))
    m.setParam("numerics/feastol", feas_tol)
    m.setParam("randomization/randomseedshift", seed)
    m.setParam("lp/threads", 1)
    m.setParam("parallel/maxnthreads", 1)
    m.setParam("timing/clocktype", 2)  # wall clock

    # Speed only (no effect on correctness): on these small convex MINLPs the
    # Ipopt-based heuristics and the aggregation separator cost ~5x the time.
    for heur in ("subnlp", "mpec", "multistart"):
        m.setParam(f"heuristics/{heur}/freq", -1)
    m.setParam("separating/aggregation/freq", -1)
    for name, value in (params or {}).items():
        m.setParam(name, value)

    def bnd(v: float) -> float | None:
        return None if not np.isfinite(v) else float(v)

    x = [
        m.addVar(name=f"x{i}", vtype=form.vtypes[i], lb=bnd(form.lb[i]), ub=bnd(form.ub[i]))
        for i in range(form.num_vars)
    ]

    def lin(cols: np.ndarray, vals: np.ndarray) -> Any:
        return quicksum(float(a) * x[j] for j, a in zip(cols, vals, strict=True))

    for i in range(form.A.shape[0]):
        cols, vals = _row_terms(form.A, i)
        expr = lin(cols, vals)
        lo, hi = form.row_lb[i], form.row_ub[i]
        if lo == hi:
            m.addCons(expr == float(lo), name=f"eq{i}")
        elif np.isfinite(hi):
            cons = m.addCons(expr <= float(hi), name=f"row{i}")
            if np.isfinite(lo):
                m.chgLhs(cons, float(lo))
        else:
            m.addCons(expr >= float(lo), name=f"row{i}")

    for k, (Ak, bk) in enumerate(form.cones):
        t = m.addVar(name=f"cone{k}_t", lb=0.0)
        u = [m.addVar(name=f"cone{k}_u{i}", lb=None) for i in range(1, Ak.shape[0])]
        for i, zi in enumerate([t, *u]):
            cols, vals = _row_terms(Ak, i)
            m.addCons(zi - lin(cols, vals) == float(bk[i]), name=f"cone{k}_def{i}")
        if u:
            m.addCons(sqrt(quicksum(ui * ui for ui in u)) <= t, name=f"cone{k}")

    obj = lin(*_row_terms(sp.csr_matrix(form.c[None, :]), 0))
    if form.Q.any():
        s = m.addVar(name="cost_epigraph", lb=None)
        L = _factor_psd(form.Q)
        if L is not None:
            Lt = sp.csr_matrix(L.T)
            y = [m.addVar(name=f"cost_y{i}", lb=None) for i in range(Lt.shape[0])]
            for i, yi in enumerate(y):
                m.addCons(yi == lin(*_row_terms(Lt, i)), name=f"cost_def{i}")
            m.addCons(0.5 * quicksum(yi * yi for yi in y) <= s, name="cost_epi")
        else:
            Qs = sp.coo_matrix(form.Q)
            quad = quicksum(
                float(q) * x[i] * x[j] for i, j, q in zip(Qs.row, Qs.col, Qs.data, strict=True)
            )
            m.addCons(0.5 * quad <= s, name="cost_epi")
        obj = obj + s
    m.setObjective(obj, sense="minimize")
    if form.constant:
        m.addObjoffset(form.constant)
    return m, x


def solve_with_scip(
    prog: MathematicalProgram,
    *,
    rel_gap: float = 1e-9,
    time_limit_s: float = 60.0,
    abs_gap: float = 1e-9,
    feas_tol: float = 1e-8,
    seed: int = 0,
    params: Mapping[str, Any] | None = None,
) -> ReferenceResult:
    """Solve `prog` to global optimality with SCIP.

    Args:
        prog: the program (only the binding types of `extract_conic_form`).
        rel_gap: SCIP ``limits/gap`` (relative gap at which to stop).
        time_limit_s: wall-clock limit; reaching it gives ``"time_limit"``
            with the incumbent (if any) in `x`.
        abs_gap: SCIP ``limits/absgap``.
        feas_tol: SCIP ``numerics/feastol`` (absolute; cones are measured as
            ``||u|| - t``, i.e. in the units of the cone's first entry).
        seed: SCIP ``randomization/randomseedshift`` (single thread, so the
            solve is deterministic for a fixed seed).
        params: further SCIP parameters (name -> value), applied last.

    Raises:
        NotImplementedError: for unsupported binding or variable types.
    """
    n = prog.num_vars()
    try:
        import pyscipopt  # noqa: F401
    except ImportError:
        return _result("scip", ReferenceStatus.UNAVAILABLE, None, n)
    t0 = time.perf_counter()
    form = extract_conic_form(prog)
    try:
        model, x = to_scip_model(
            form,
            rel_gap=rel_gap,
            abs_gap=abs_gap,
            time_limit_s=time_limit_s,
            feas_tol=feas_tol,
            seed=seed,
            params=params,
        )
        build_ms = 1e3 * (time.perf_counter() - t0)
        model.optimize()
        solve_ms = 1e3 * model.getSolvingTime()
        if model.getStatus() == "inforunbd":
            # Dual reductions could not tell infeasible from unbounded: re-solve without.
            model.freeTransform()
            model.setParam("misc/allowstrongdualreds", False)
            model.setParam("misc/allowweakdualreds", False)
            model.optimize()
            solve_ms += 1e3 * model.getSolvingTime()
    except Exception as err:  # SCIP raises plain Exceptions on internal errors
        return _result("scip", ReferenceStatus.ERROR, form, n,
                       build_ms=1e3 * (time.perf_counter() - t0),
                       message=f"{type(err).__name__}: {err}")
    scip_status = model.getStatus()
    status = {
        "optimal": ReferenceStatus.OPTIMAL,
        "gaplimit": ReferenceStatus.OPTIMAL,
        "infeasible": ReferenceStatus.INFEASIBLE,
        "unbounded": ReferenceStatus.UNBOUNDED,
        "timelimit": ReferenceStatus.TIME_LIMIT,
    }.get(scip_status, ReferenceStatus.ERROR)
    if status == ReferenceStatus.ERROR:
        return _result("scip", status, form, n, None, solve_ms, build_ms,
                       message=f"SCIP status {scip_status}")
    if model.getNSols() > 0 and status in (ReferenceStatus.OPTIMAL, ReferenceStatus.TIME_LIMIT):
        sol = model.getBestSol()
        xv = np.array([model.getSolVal(sol, v) for v in x])
        gap = float(model.getGap())
        return _result("scip", status, form, n, xv, solve_ms, build_ms, gap)
    return _result("scip", status, form, n, None, solve_ms, build_ms)


# ---------------------------------------------------------------------------
# Gurobi
# ---------------------------------------------------------------------------

_GUROBI_ENV: Any = None


def _gurobi_status_name(code: int) -> str:
    """Gurobi's name for a status code (e.g. ``"NUMERIC"``), for error messages."""
    from gurobipy import GRB

    names = {getattr(GRB.Status, k): k for k in dir(GRB.Status) if k.isupper()}
    return names.get(code, str(code))


def gurobi_environment() -> Any:
    """A cached, silent Gurobi environment (raises GurobiError without licence)."""
    global _GUROBI_ENV
    if _GUROBI_ENV is None:
        import gurobipy as gp

        env = gp.Env(empty=True)
        env.setParam("OutputFlag", 0)
        env.start()
        _GUROBI_ENV = env
    return _GUROBI_ENV


def to_gurobi_model(
    form: ConicForm,
    env: Any,
    *,
    rel_gap: float = 1e-9,
    time_limit_s: float = 60.0,
    feas_tol: float = 1e-9,
    seed: int = 0,
) -> tuple[Any, Any]:
    """Build a `gurobipy.Model` for `form`; returns ``(model, x_mvar)``.

    The cost Hessian is passed directly (Gurobi checks convexity itself). A
    cone whose first entry is a constant ``r`` becomes the convex quadratic
    constraint ``||A x + b||² <= r²`` on x; otherwise ``t``/``u`` entries that
    are plain variables are reused (a reused ``t`` gets ``lb >= 0``, implied by
    the cone) and the rest get auxiliary variables, giving the SOC form
    ``uᵀu <= t², t >= 0``. This keeps the variable count low, which matters
    for the size-limited licence (200 variables once quadratics appear).
    """
    import gurobipy as gp
    from gurobipy import GRB

    m = gp.Model("drake_reference", env=env)
    m.Params.OutputFlag = 0
    m.Params.Threads = 1
    m.Params.Seed = seed
    m.Params.MIPGap = rel_gap
    m.Params.MIPGapAbs = 1e-9
    m.Params.TimeLimit = max(time_limit_s, 0.0)
    m.Params.FeasibilityTol = feas_tol
    m.Params.IntFeasTol = max(feas_tol, 1e-9)
    m.Params.OptimalityTol = 1e-9
    # The default 1e-6 stops the QCP barrier early enough to leave ~1e-7
    # relative suboptimality on MI-SOCPs; 1e-9 removes it.
    m.Params.BarQCPConvTol = 1e-9

    lb = form.lb.copy()
    n = form.num_vars

    # Plain-variable cone entries: z_i = x_j exactly. Decide reuse first so
    # that a reused t can have its lower bound tightened before creation.
    plans = []
    for Ak, bk in form.cones:
        direct: list[int | None] = []
        for i in range(Ak.shape[0]):
            cols, vals = _row_terms(Ak, i)
            ok = len(cols) == 1 and vals[0] == 1.0 and bk[i] == 0.0
            direct.append(int(cols[0]) if ok else None)
        used = [j for j in direct if j is not None]
        if len(used) != len(set(used)):
            direct = [None] * len(direct)
        # A constant, non-negative first entry (e.g. a reachability radius).
        t_const = len(_row_terms(Ak, 0)[0]) == 0 and bk[0] >= 0.0
        if direct[0] is not None:
            lb[direct[0]] = max(lb[direct[0]], 0.0)
        plans.append((direct, t_const))

    vt = {"C": GRB.CONTINUOUS, "B": GRB.BINARY}
    x = m.addMVar(
        n,
        lb=np.where(np.isfinite(lb), lb, -GRB.INFINITY),
        ub=np.where(np.isfinite(form.ub), form.ub, GRB.INFINITY),
        vtype=[vt[t] for t in form.vtypes],
        name="x",
    )

    xs = x.tolist()  # scalar Vars: much faster than indexing the MVar
    A, lo, hi = form.A, form.row_lb, form.row_ub
    eq = lo == hi
    le = ~eq & np.isfinite(hi)
    ge = ~eq & np.isfinite(lo)
    for mask, sense, rhs in (
        (eq, GRB.EQUAL, hi),
        (le, GRB.LESS_EQUAL, hi),
        (ge, GRB.GREATER_EQUAL, lo),
    ):
        if mask.any():
            m.addMConstr(A[mask], x, sense, rhs[mask])

    for k, ((Ak, bk), (direct, t_const)) in enumerate(zip(form.cones, plans, strict=True)):
        if Ak.shape[0] == 1:
            m.addConstr(Ak @ x + bk >= 0.0, name=f"cone{k}")
            continue
        if t_const:
            r = float(bk[0])
            Ar, br = Ak[1:], bk[1:]
            m.addConstr(
                x @ (Ar.T @ Ar).toarray() @ x + 2.0 * (Ar.T @ br) @ x + float(br @ br) <= r * r,
                name=f"cone{k}",
            )
            continue
        z = []
        for i, j in enumerate(direct):
            if j is not None:
                z.append(xs[j])
            else:
                zi = m.addVar(lb=0.0 if i == 0 else -GRB.INFINITY, name=f"cone{k}_z{i}")
                cols, vals = _row_terms(Ak, i)
                m.addConstr(
                    zi - gp.quicksum(float(a) * xs[c] for c, a in zip(cols, vals, strict=True))
                    == float(bk[i]),
                    name=f"cone{k}_def{i}",
                )
                z.append(zi)
        m.addConstr(gp.quicksum(zi * zi for zi in z[1:]) <= z[0] * z[0], name=f"cone{k}")

    obj = form.c @ x + form.constant
    if form.Q.any():
        obj = obj + 0.5 * (x @ form.Q @ x)
    m.setObjective(obj, GRB.MINIMIZE)
    return m, x


def solve_with_gurobi(
    prog: MathematicalProgram,
    *,
    rel_gap: float = 1e-9,
    time_limit_s: float = 60.0,
    feas_tol: float = 1e-9,
    seed: int = 0,
) -> ReferenceResult:
    """Solve `prog` to global optimality with Gurobi (``Threads=1``, silent).

    Args:
        prog: the program (only the binding types of `extract_conic_form`).
        rel_gap: ``MIPGap``.
        time_limit_s: ``TimeLimit``; reaching it gives ``"time_limit"``.
        feas_tol: ``FeasibilityTol`` and ``IntFeasTol`` (Gurobi's minimum 1e-9).
        seed: ``Seed``.

    Returns status ``"license_limit"`` (no exception) when the size-limited
    licence refuses the model, ``"unavailable"`` when gurobipy is missing or
    no licence can be obtained.

    Raises:
        NotImplementedError: for unsupported binding or variable types.
    """
    n = prog.num_vars()
    try:
        import gurobipy as gp
        from gurobipy import GRB
    except ImportError:
        return _result("gurobi", ReferenceStatus.UNAVAILABLE, None, n)
    t0 = time.perf_counter()
    form = extract_conic_form(prog)
    try:
        env = gurobi_environment()
    except gp.GurobiError:
        return _result("gurobi", ReferenceStatus.UNAVAILABLE, form, n)  # no licence at all
    model = None
    try:
        model, x = to_gurobi_model(
            form, env, rel_gap=rel_gap, time_limit_s=time_limit_s, feas_tol=feas_tol, seed=seed
        )
        build_ms = 1e3 * (time.perf_counter() - t0)
        model.optimize()
        solve_ms = 1e3 * model.Runtime
        if model.Status == GRB.INF_OR_UNBD:
            model.Params.DualReductions = 0
            model.optimize()
            solve_ms += 1e3 * model.Runtime
        status = {
            GRB.OPTIMAL: ReferenceStatus.OPTIMAL,
            GRB.INFEASIBLE: ReferenceStatus.INFEASIBLE,
            GRB.UNBOUNDED: ReferenceStatus.UNBOUNDED,
            GRB.TIME_LIMIT: ReferenceStatus.TIME_LIMIT,
        }.get(model.Status, ReferenceStatus.ERROR)
        if status == ReferenceStatus.ERROR:
            return _result("gurobi", status, form, n, None, solve_ms, build_ms,
                           message=f"Gurobi status {_gurobi_status_name(model.Status)}")
        if model.SolCount > 0 and status in (ReferenceStatus.OPTIMAL, ReferenceStatus.TIME_LIMIT):
            gap = (float(model.MIPGap) if model.IsMIP
                   else (0.0 if status == ReferenceStatus.OPTIMAL else np.inf))
            return _result("gurobi", status, form, n, np.asarray(x.X), solve_ms, build_ms, gap)
        return _result("gurobi", status, form, n, None, solve_ms, build_ms)
    except gp.GurobiError as err:
        build_ms = 1e3 * (time.perf_counter() - t0)
        if err.errno == GRB.Error.SIZE_LIMIT_EXCEEDED:
            return _result("gurobi", ReferenceStatus.LICENSE_LIMIT, form, n, build_ms=build_ms)
        return _result("gurobi", ReferenceStatus.ERROR, form, n, build_ms=build_ms,
                       message=f"GurobiError {err.errno}: {err}")
    finally:
        if model is not None:
            model.dispose()
