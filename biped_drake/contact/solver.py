"""The impulse solver's front end (paper Eqs 66-84): exact shortcuts first, Clarabel last.

`ImpulseSolver` assembles the problem of Eqs 66-71 (`problem._setup`: one envelope Cholesky
factorization of H, Q_1 = G^T G, q_1), then tries in order the certified methods: the
stick/separate shortcut (`active_set._stick_kernel`), the active set on the twist form
(`active_set.TwistActiveSet`, when the points' rigid groups are given), the compiled
interior point (`interior_point`, default on) and finally Clarabel through a Drake
MathematicalProgram
(exact second-order cones, Eq 69), built once per number of points with only the cost
updated per step; v_+ follows from the impulses by Eq 66 (`problem._finish`). Every
shortcut's answer is used only when it certifies the KKT conditions (Eqs 79-84, `certify`).
Imports: numpy, pydrake.solvers, biped_drake._jit, biped_drake.contact.
"""

from __future__ import annotations

import numpy as np
from pydrake.solvers import ClarabelSolver, MathematicalProgram, SolverOptions

from biped_drake._jit import kernel
from biped_drake.contact.active_set import TwistActiveSet, _stick_kernel
from biped_drake.contact.certify import _margins
from biped_drake.contact.interior_point import _IPM_EXTRA, _IPM_ITERATIONS, _interior_point
from biped_drake.contact.problem import (
    ImpulseResult,
    _check_friction,
    _check_groups,
    _check_problem,
    _check_restitution,
    _check_spd,
    _finish,
    _frames,
    _setup,
)

__all__ = ["ImpulseSolver", "solve_impulse"]

_RETRY_STATUSES = ("AlmostSolved", "MaxIterations", "NumericalError", "InsufficientProgress")
# Clarabel's "no minimum": a ray f in the cones with K f = 0 (Q_1 f = 0) and q_1 . f < 0,
# possible only when some normal target is > 0 (q_1 . f = -sum target_i f_n,i there).
_UNBOUNDED_STATUSES = ("DualInfeasible", "AlmostDualInfeasible")


class ImpulseSolver:
    """The contact impulse problem (Eqs 68-71) with the exact cone (Eq 69).

    friction μ >= 0, restitution λ in [0, 1]. The certified steps first, Clarabel only when
    they do not certify a solution: ``stick_shortcut``, the stick/separate guess;
    ``active_set``, the active-set method on the twist form (for points whose rigid groups
    are given to `solve`), ``max_active_set`` the most guesses it solves (1: the all-stick
    guess only); ``interior_point`` (default on), the compiled interior point after the
    active set, at most ``max_interior_point`` iterations, its answer accepted only when it
    certifies the KKT conditions (as accurate as Clarabel and 3-5x faster); what it does not
    certify goes to Drake (MathematicalProgram + Clarabel), the checked fallback; False
    sends every uncertified step to Clarabel directly. ``tolerance``: the relative KKT
    tolerance of every certificate (of |q_1|_max) and Clarabel's gap/feasibility tolerances
    (on the problem scaled by max diag Q_1 and |q_1|_max); ``max_iterations``: Clarabel's
    max_iter; ``relax_targets``: when Clarabel finds the problem unbounded (a jam), drop the
    positive normal targets and solve again instead of raising. Counters: num_stick,
    num_active_set, num_interior_point, num_clarabel, num_relaxed.
    """

    def __init__(
        self,
        friction: float,
        restitution: float,
        *,
        stick_shortcut: bool = True,
        active_set: bool = True,
        max_active_set: int = 3,
        max_iterations: int = 100,
        tolerance: float = 1e-8,
        interior_point: bool = True,
        max_interior_point: int = _IPM_ITERATIONS,
        relax_targets: bool = False,
    ):
        self.friction = _check_friction(friction)
        self.restitution = _check_restitution(restitution)
        for name, value in (
            ("max_iterations", max_iterations),
            ("max_active_set", max_active_set),
            ("max_interior_point", max_interior_point),
        ):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise TypeError(f"{name} must be an int, got {type(value).__name__}")
            if value < 1:
                raise ValueError(f"{name} must be >= 1, got {value}")
        tolerance = float(tolerance)
        if not (0.0 < tolerance < 1e-2):
            raise ValueError(f"tolerance must be in (0, 1e-2), got {tolerance}")
        self.shortcut = bool(stick_shortcut)
        self.active_set = bool(active_set)
        self.interior_point = bool(interior_point)
        self.max_active_set = int(max_active_set)
        self.max_interior_point = int(max_interior_point)
        self.relax_targets = bool(relax_targets)  # see `_after_setup`; False: raise instead
        self.tolerance = tolerance
        self._solver = ClarabelSolver()
        if not self._solver.available():  # pragma: no cover - Clarabel ships with Drake
            raise RuntimeError("Drake's Clarabel solver is not available")
        self._options = self._make_options(int(max_iterations), tolerance, retry=False)
        self._retry_options = self._make_options(4 * int(max_iterations), tolerance, retry=True)
        self._mu_cone, self._mu_dual, self._w_factor = _margins(self.friction)
        self._twist = TwistActiveSet(self.friction, self._mu_cone, self._mu_dual, self._w_factor)
        self._dim = 3 if self.friction > 0.0 else 1  # μ = 0: normal impulses only
        self._programs: dict[int, tuple] = {}
        self._workspaces: dict[tuple[int, int], tuple] = {}
        self.num_stick = 0  # number of accepted stick/separate shortcuts so far
        self.num_active_set = 0  # number of problems certified by the active set so far
        self.num_interior_point = 0  # number of certified compiled interior-point solves
        self.num_clarabel = 0  # number of Clarabel solves so far
        self.num_relaxed = 0  # number of steps whose positive normal targets were dropped

    def _workspace(self, m: int, nv: int) -> tuple:
        """Return the work arrays of `_setup_and_stick` for m points and nv velocities."""
        key = (m, nv)
        ws = self._workspaces.get(key)
        if ws is None:
            r = self._dim * m
            ws = self._workspaces[key] = (
                np.zeros((nv, nv)),  # L
                np.zeros((r, nv)),  # GT
                np.zeros(nv, dtype=np.int64),  # first (envelope of L)
                np.zeros(nv),  # v_free
                np.zeros(r),  # q
                np.zeros((r, r)),  # Q
                np.zeros(m),  # target
                np.zeros((m, 3, 3)),  # R_WC
                np.zeros(r),  # f (the shortcut's)
            )
        return ws

    def _make_options(self, max_iter: int, tol: float, retry: bool) -> SolverOptions:
        opts = SolverOptions()
        sid = self._solver.id()
        opts.SetOption(sid, "max_iter", max_iter)
        for key in ("tol_gap_abs", "tol_gap_rel", "tol_feas"):
            opts.SetOption(sid, key, tol)
        if retry:  # the fallback after a numerical failure: stronger static regularization
            opts.SetOption(sid, "static_regularization_constant", 1e-7)
        return opts

    # ------------------------------------------------------------------ entry points
    def solve(self, H, J, n_W, v_minus, dfb, bias=None, groups=None, p_W=None) -> ImpulseResult:
        """Return the impulses (world and local, [N s]) and v_+ of Eqs 66-71 for m points.

        H (nv,nv) SPD; J (m,3,nv) world point Jacobians; n_W (m,3) unit normals; v_minus,
        dfb (nv,) [N s]; bias (m,) [m/s] or None (see `penetration_bias`); groups (m,) int
        and p_W (m,3) [m]: the rigid body of each point (points of a group share a rigid
        motion: J_i = [-[p_i x] | I] S_g) and its position, which enable the active set and
        the compiled interior point (None: the stick/separate shortcut and Clarabel only).
        Raises ValueError on bad input and RuntimeError naming Clarabel's status if it fails.
        """
        H, J, n_W, v_minus, dfb, bias = _check_problem(H, J, n_W, v_minus, dfb, bias)
        groups, p_W = _check_groups(groups, p_W, J.shape[0])
        return self._solve(H, J, n_W, v_minus, dfb, bias, groups, p_W)

    def _solve(self, H, J, n_W, v_minus, dfb, bias, groups=None, p_W=None) -> ImpulseResult:
        """`solve` without input validation (the plant's hot path)."""
        m = J.shape[0]
        if m == 0:
            z3 = np.zeros((0, 3))
            v_free = v_minus + np.linalg.solve(_check_spd(H), dfb)
            return ImpulseResult(z3, z3, v_free, np.zeros(0), "none", 0)
        d = self._dim
        nv = H.shape[0]
        ws = self._workspace(m, nv)
        v_plus, f_C, f_W = np.empty(nv), np.empty((m, 3)), np.empty((m, 3))  # the results
        status, up, tol = _setup_and_stick(
            H, J, n_W, v_minus, dfb, np.zeros(m) if bias is None else bias, self.restitution,
            d, self.tolerance, self._mu_cone, self._mu_dual, self.shortcut, ws, v_plus, f_C,
            f_W,
        )  # fmt: skip
        if up:
            f_W = f_C  # flat ground: the local frames are W
        if status < 0:
            raise ValueError("H must be symmetric positive definite (Cholesky failed)")
        method, iterations = self._after_setup(status, up, tol, ws, groups, p_W, v_plus, f_C, f_W)
        return ImpulseResult(f_W, f_C, v_plus, ws[6].copy(), method, iterations)

    def _after_setup(self, status, up, tol, ws, groups, p_W, v_plus, f_C, f_W) -> tuple:
        """Return (method, iterations) after `_setup_and_stick`'s status 0 or 1: count an
        accepted shortcut (1), else solve the problem set up in ws by the active set, the
        compiled interior point and Clarabel in turn and fill v_plus, f_C, f_W (Eq 66)."""
        if status == 1:
            self.num_stick += 1
            return "stick", 0
        L, GT, _, v_free, q, Q, target, R_WC, _ = ws
        d = self._dim
        m = target.shape[0]
        f = None
        method = "clarabel"
        iterations = 0
        if self.active_set and d == 3 and groups is not None:
            f, iterations = self._twist.solve(
                Q, q, target, groups, p_W, R_WC, up, tol, self.max_active_set
            )
            if f is not None:
                method = "active_set"
                self.num_active_set += 1
            elif self.interior_point:
                f, iterations, ok = _interior_point(
                    Q, q, self.friction, tol, self._mu_cone, self._mu_dual, self._w_factor,
                    self.max_interior_point, _IPM_EXTRA,
                )  # fmt: skip
                if ok:
                    method = "interior_point"
                    self.num_interior_point += 1
                else:
                    f = None
        if f is None:
            relaxable = self.relax_targets and bool((target > 0.0).any())
            f, iterations = self._clarabel(Q, q, m, d, relaxable)
        if f is None:
            # Unbounded (a jam: impulses in the cones with zero net effect, K f = 0, e.g.
            # two points of one foot pushed apart by opposite tile walls along a line inside
            # both cones) because the positive targets (position correction, restitution)
            # ask what no motion gives. Drop them: with target <= 0, q_1 . f >= 0 on every
            # such ray, so the velocity-level problem always has a minimum.
            self.num_relaxed += 1
            for i in range(m):
                if target[i] > 0.0:
                    q[d * i + d - 1] += target[i]
                    target[i] = 0.0
            f, iterations = self._clarabel(Q, q, m, d)
        _finish(L, GT, v_free, f, R_WC, up, d, v_plus, f_C, f_W)  # Eq 66
        return method, iterations

    # ------------------------------------------------------------------ Clarabel
    def _program(self, m: int):
        """Return the cached (program, variables, cost binding) for m active points."""
        entry = self._programs.get(m)
        if entry is None:
            d = self._dim
            prog = MathematicalProgram()
            z = prog.NewContinuousVariables(d * m, "df")
            cost = prog.AddQuadraticCost(np.eye(d * m), np.zeros(d * m), z, is_convex=True)
            if d == 3:
                # Eq 69 in the local frame (t1, t2, n): mu z_n >= ||(z_t1, z_t2)||.
                A = np.zeros((3, 3))
                A[0, 2] = self.friction
                A[1, 0] = 1.0
                A[2, 1] = 1.0
                zero = np.zeros(3)
                for i in range(m):
                    prog.AddLorentzConeConstraint(A, zero, z[3 * i : 3 * i + 3])
            else:
                prog.AddBoundingBoxConstraint(0.0, np.inf, z)  # Eq 82 only
            entry = (prog, z, cost)
            self._programs[m] = entry
        return entry

    def _clarabel(self, Q, q, m, d, relaxable=False):
        """Return (f (d m,), iterations) from Clarabel on the scaled problem, or raise
        (relaxable: return (None, iterations) instead when it is unbounded).

        Q = Q_1 = G^T G (G = L^-1 K_C, L the Cholesky factor of H): exactly PSD, so the
        solver needs no regularization and returns a central (evenly distributed) optimum
        of the family of impulses the singular Q_1 allows. Scaled by max diag Q_1 and
        |q_1|_max, its absolute tolerances are relative to the step's own scales.
        """
        sQ = float(np.max(np.diag(Q)))
        sq = float(np.max(np.abs(q)))
        if sq == 0.0 or sQ == 0.0:  # no load at all: zero impulse is optimal
            return np.zeros(d * m), 0
        prog, z, cost = self._program(m)
        cost.evaluator().UpdateCoefficients(Q / sQ, q / sq, 0.0, True)
        result = self._solver.Solve(prog, None, self._options)
        status = result.get_solver_details().status
        iterations = result.get_solver_details().iterations
        if not result.is_success() and status in _RETRY_STATUSES:
            result = self._solver.Solve(prog, None, self._retry_options)  # defined fallback
            status = result.get_solver_details().status
            iterations += result.get_solver_details().iterations
        self.num_clarabel += 1
        if relaxable and status in _UNBOUNDED_STATUSES:
            return None, iterations
        if not result.is_success():
            raise RuntimeError(
                f"contact impulse problem ({m} points) not solved: Clarabel status {status} "
                f"({result.get_solution_result().name}) after {iterations} iterations"
            )
        return result.GetSolution(z) * (sq / sQ), iterations


def solve_impulse(H, J, n_W, v_minus, dfb, friction, restitution, bias=None) -> ImpulseResult:
    """Return the `ImpulseResult` of Eqs 66-71 (one-off; reuse an `ImpulseSolver` per run)."""
    return ImpulseSolver(friction, restitution).solve(H, J, n_W, v_minus, dfb, bias)


@kernel
def _setup_and_stick(
    H,
    J,
    n_W,
    v,
    dfb,
    bias,
    restitution,
    d,
    tolerance,
    mu_cone,
    mu_dual,
    shortcut,
    ws,
    v_plus,
    f_C,
    f_W,
):  # pragma: no cover - compiled
    """Set up the problem (`_setup`) in the workspace ws and try the stick/separate shortcut.

    One compiled call for the common step. ws = (L, GT, first, v_free, q, Q, target, R_WC,
    f) for this (m, nv). Returns (status, up, tol): status -1: H not positive definite; 1:
    the shortcut certified f, and v_plus (nv,), f_C, f_W (m,3) hold its solution
    (`_finish`); 0: it did not or was not asked (shortcut False). up: every normal is +z
    (flat ground: local frames = W); tol = tolerance |q_1|_max.
    """
    L, GT, first, v_free, q, Q, target, R, f = ws
    m = J.shape[0]
    up = True
    for i in range(m):
        if n_W[i, 2] != 1.0:
            up = False
    if not up:
        R[:] = _frames(n_W)
    if not _setup(H, J, R, up, v, dfb, bias, restitution, d, L, GT, first, v_free, q, Q, target):
        return -1, up, 0.0
    tol = tolerance * np.abs(q).max()
    if shortcut:
        f_S, ok = _stick_kernel(Q, q, d, tol, mu_cone, mu_dual)
        f[:] = f_S
        if ok:
            _finish(L, GT, v_free, f, R, up, d, v_plus, f_C, f_W)
            return 1, up, tol
    return 0, up, tol
