"""Foot-wrench QP of Fujimoto & Kawamura (1998), Eqs 17-36: u_E* distributed to the feet.

``FootWrenchQP`` distributes the ideal wrench u_E* of Eq 16 (`biped_drake.control.posture`)
to the two feet under the contact limits (repulsive normal force, linearized friction cone,
yaw friction, ZMP inside the sole): min J_main + eps J_sub (Eqs 22-27) s.t. Eqs 28-34.

Conventions: f_A = [f_R, n_R, f_L, n_L] (Eq 13), world frame, n_* the moment about the foot
center (the center of the sole). r_R, r_L are the foot centers relative to the COM, world.
The contact limits are written in each foot's frame F (R_WF maps F vectors to world), so a
yawed or tilted foot is handled; with R_WF = I they are exactly the paper's Eq 29.

Build, solve, check apart: ``wrench_map`` (Eq 14) and ``foot_constraint_matrix`` (Eq 29) are
the matrices; the compiled assembly (`biped_drake.control.foot_wrench_kernel`) fills the QP
of Eq 35; the solve is the certified active set (`biped_drake.control.qp_active_set`) and,
when it does not certify,
the MathematicalProgram built once and solved by Clarabel; ``FootWrenchInfo`` holds the
diagnostics. Measurements behind the choices: docs/decisions.md, "Posture QP".

Imports: numpy, math, pydrake.solvers, biped_drake (`rotation`, `control`).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from pydrake.solvers import ClarabelSolver, MathematicalProgram, SolverOptions

from biped_drake.control.foot_wrench_kernel import (
    INVALID,
    NO_SUPPORT,
    diagnostics,
    foot_wrench_kernel,
)
from biped_drake.control.posture import _fast_array, _scalar, _vector
from biped_drake.control.qp_active_set import GUESS, NEED_SOLVER
from biped_drake.rotation import check_rotation, cross, skew

__all__ = [
    "FOOT_HALF_LENGTH",
    "FOOT_HALF_WIDTH",
    "FootWrenchInfo",
    "FootWrenchQP",
    "foot_constraint_matrix",
    "wrench_about_com",
    "wrench_map",
]

_logger = logging.getLogger(__name__)

FOOT_HALF_LENGTH = 0.1  # [m], d_x: half of the 0.2 m sole length (Eq 21)
FOOT_HALF_WIDTH = 0.05  # [m], d_y: half of the 0.1 m sole width (Eq 20)

_EYE3 = np.eye(3)
_EYE3.setflags(write=False)


def _flag(name: str, value) -> bool:
    """Return a support flag as bool; accept bool, numpy bool or the integers 0/1."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)) and value in (0, 1):
        return bool(value)
    raise TypeError(f"{name} must be a bool, got {value!r}")


def _box(value, d_x: float, d_y: float) -> tuple[float, float]:
    """Return a double-support ZMP box (d_x', d_y') [m], each in (0, the single-support one]."""
    try:
        bx, by = (float(b) for b in value)
    except (TypeError, ValueError):
        raise ValueError(f"double_support_box must be two numbers [m], got {value!r}") from None
    if not (0.0 < bx <= d_x and 0.0 < by <= d_y):
        raise ValueError(
            f"double_support_box must be in (0, d_x] x (0, d_y] = (0, {d_x}] x (0, {d_y}] m, "
            f"got ({bx}, {by})"
        )
    return bx, by


def _positive_weights(weights) -> np.ndarray:
    """Return the C1 diagonal (6,) (Eq 26) as floats; ValueError unless each is > 0."""
    w = _vector("weights", weights, 6)
    if not np.all(w > 0.0):
        raise ValueError(f"weights must be > 0, got {w}")
    return w


def _status(result) -> str:
    """Return the solver's own status string (e.g. Clarabel's "Solved"), else the Drake one."""
    try:
        return str(result.get_solver_details().status)
    except (RuntimeError, AttributeError):  # no details (solver did not run) or no .status
        return result.get_solution_result().name


# ----------------------------------------------------------------------------------------------
# Eqs 14, 17-21, 29: wrench map and contact limits
# ----------------------------------------------------------------------------------------------


def wrench_map(r_R, r_L) -> np.ndarray:
    """Return K~ (6, 12) of Eq 14, mapping f_A (world) to [force; moment about the COM] (world)."""
    r_R = _vector("r_R", r_R, 3)
    r_L = _vector("r_L", r_L, 3)
    K = np.zeros((6, 12))
    K[:3, 0:3] = _EYE3
    K[:3, 6:9] = _EYE3
    K[3:, 0:3] = skew(r_R)
    K[3:, 3:6] = _EYE3
    K[3:, 6:9] = skew(r_L)
    K[3:, 9:12] = _EYE3
    return K


def wrench_about_com(f_A, r_R, r_L) -> np.ndarray:
    """Return K~ f_A (6,) = [f_R + f_L; n_R + r_R x f_R + n_L + r_L x f_L] [N, N m], world."""
    f_A = _vector("f_A", f_A, 12)
    r_R = _vector("r_R", r_R, 3)
    r_L = _vector("r_L", r_L, 3)
    f_R, n_R, f_L, n_L = f_A[0:3], f_A[3:6], f_A[6:9], f_A[9:12]
    return np.r_[f_R + f_L, n_R + cross(r_R, f_R) + n_L + cross(r_L, f_L)]


def foot_constraint_matrix(mu, mu_yaw, d_x, d_y, R_WF=None) -> np.ndarray:
    """Return A' (12, 6) of Eq 29 acting on one foot's [f; n] in world: A' diag(R_WF^T, R_WF^T).

    Rows (foot frame): +-f_x <= mu f_z, +-f_y <= mu f_z (Eq 18 as a pyramid), f_z <= z and
    -f_z <= 0 (Eq 17; rows 5/6), +-n_x <= d_y f_z, +-n_y <= d_x f_z (Eqs 20-21, ZMP),
    +-n_z <= mu' f_z (Eq 19). The matching right side is b' = [0, 0, 0, 0, z, 0, ..., 0].
    """
    mu = _scalar("mu", mu, low=0.0, strict=False)
    mu_yaw = _scalar("mu_yaw", mu_yaw, low=0.0, strict=False)
    d_x = _scalar("d_x", d_x, low=0.0, strict=True)
    d_y = _scalar("d_y", d_y, low=0.0, strict=True)
    A_foot = _paper_foot_matrix(mu, mu_yaw, d_x, d_y)
    if R_WF is None:
        return A_foot
    R_FW = check_rotation("R_WF", R_WF).T
    return np.hstack([A_foot[:, :3] @ R_FW, A_foot[:, 3:] @ R_FW])


def _paper_foot_matrix(mu: float, mu_yaw: float, d_x: float, d_y: float) -> np.ndarray:
    """Return A' of Eq 29 (12, 6) for a foot whose frame is the world frame."""
    A = np.zeros((12, 6))
    A[0:2, 0] = (1.0, -1.0)  # |f_x| <= mu f_z      (Eq 18, linearized)
    A[2:4, 1] = (1.0, -1.0)  # |f_y| <= mu f_z
    A[0:4, 2] = -mu
    A[4:6, 2] = (1.0, -1.0)  # 0 <= f_z <= z        (Eqs 17, 33-34)
    A[6:8, 3] = (1.0, -1.0)  # |n_x| <= d_y f_z     (Eq 20)
    A[6:8, 2] = -d_y
    A[8:10, 4] = (1.0, -1.0)  # |n_y| <= d_x f_z    (Eq 21)
    A[8:10, 2] = -d_x
    A[10:12, 5] = (1.0, -1.0)  # |n_z| <= mu' f_z   (Eq 19)
    A[10:12, 2] = -mu_yaw
    return A


@dataclass(frozen=True)
class FootWrenchInfo:
    """Diagnostics of one FootWrenchQP.solve.

    wrench: realized K~ f_A (6,) [N, N m] world, about the COM; cost: J_main + eps J_sub;
    cost_main: J_main (Eq 22); max_violation: largest A f_A - b over all contact limits
    [N or N m] (<= 0 when feasible); status: the solver's status string, "no_support" when no
    foot supports (f_A = 0 without a solve), "active_set" when the exact active-set layer
    answered (certified, no solver run); success: the answer is certified or the solver
    reported success; used_fallback: the closed-form fallback replaced a failed solve.
    """

    wrench: np.ndarray
    cost: float
    cost_main: float
    max_violation: float
    status: str
    success: bool
    used_fallback: bool


class FootWrenchQP:
    """Foot-wrench distribution QP of Eqs 22-36, built once and re-solved with new data.

    min_f 1/2 f^T Q f - c0^T f  s.t.  A f <= b  (Eqs 35-36), f = f_A (12,) world, with
    Q = K~^T C1 K~ + eps C2, c0 = K~^T C1 u_E*, C1 = diag(w1..w6) (Eq 26), C2 of Eq 27 and
    A = diag(A'_R, A'_L) in each foot's frame (Eqs 28-34).

    - The program's variable is the deviation df = f_A - f0 from the closed-form balanced
      realization f0 of u_E* (K~ f0 = u_E*, C2 f0 = 0 by default): the same QP, but the
      objective the solver sees is J itself rather than J - |u_E*|^2 / 2, so Clarabel's
      relative gap tolerance is relative to J.
    - In single support the swing foot's wrench is pinned to zero by its limits (z = 0) and
      Eq 27's J_sub would reduce to |[f; n]_stance|^2 / 2, a regularizer that shrinks the
      stance wrench by ~eps / w (u_E* would never be realized exactly). J_sub balances the two
      feet, so by default it is replaced in single support by |swing wrench|^2 / 2 (zero at the
      solution; keeps Q positive definite). ``sub_index_in_single_support=True`` keeps Eq 27
      as printed.
    - Solve order: the certified active set first (``active_set=True``; `qp_active_set`) on
      the supporting feet's variables (6 or 12; a swing foot is pinned to zero), starting
      from the previous active set of the same support phase. An answer is accepted only if
      it certifies the KKT conditions to 1e-12 relative, which for this convex QP makes it
      the optimum; otherwise (e.g. a singular Q when eps = 0 in double support) the program
      is updated and solved by Clarabel (created once; gap/feasibility tolerances 1e-11).
      ``solver_stats()`` counts the paths; ``active_set = False`` (constructor or attribute)
      solves every problem with Clarabel.
    - ``double_support_box``: a smaller ZMP box for each sole while both feet support
      (default: the same box). The paper's ZMP jumps to the new stance foot at the step
      switch, and the QP then asks both soles for their box's corner during the short double
      support; a foot just landed, not yet flat on the ground, then rocks on that corner.
      The known-terrain controller keeps both centres of pressure nearer the soles' centres
      during the load transfer (docs/decisions.md, "Centre of pressure in the load transfer").
    - Fallback: when Clarabel does not report success, the answer is a closed-form feasible
      distribution (``fallback_distribution``), ``num_failures`` is incremented,
      ``last_info.used_fallback`` is set and a warning logged.
    """

    _SOLVER_TOLERANCE = 1e-11  # Clarabel's gap/feasibility tolerances (docs/decisions.md)

    def __init__(
        self,
        *,
        mu: float,
        mu_yaw: float,
        d_x: float = FOOT_HALF_LENGTH,
        d_y: float = FOOT_HALF_WIDTH,
        weights=(1.0, 1.0, 1.0, 1.0, 1.0, 1.0),
        eps: float = 1e-3,
        f_z_max: float = math.inf,
        sub_index_in_single_support: bool = False,
        active_set: bool = True,
        double_support_box=None,
    ):
        """Build the program once; mu, mu' (mu_yaw [m]) friction, d_x, d_y [m], C1 weights,
        eps >= 0 (Eq 24), f_z_max [N] normal-force bound of a supporting foot (Eqs 33-34);
        active_set: try the certified exact active-set layer before the solver;
        double_support_box: (d_x, d_y) [m] of each sole's ZMP box while both feet support
        (each at most the single-support one), or None: the same box in every phase (Eqs 20-21).
        """
        mu = _scalar("mu", mu, low=0.0, strict=False)
        mu_yaw = _scalar("mu_yaw", mu_yaw, low=0.0, strict=False)
        d_x = _scalar("d_x", d_x, low=0.0, strict=True)
        d_y = _scalar("d_y", d_y, low=0.0, strict=True)
        w = _positive_weights(weights)
        w.setflags(write=False)
        eps = _scalar("eps", eps, low=0.0, strict=False)
        f_z_max = _scalar("f_z_max", f_z_max, low=0.0, strict=True, allow_inf=True)
        paper_sub = _flag("sub_index_in_single_support", sub_index_in_single_support)
        self.active_set = _flag("active_set", active_set)
        # Fixed at construction (read-only properties; the program is built from them).
        self._mu, self._mu_yaw, self._d_x, self._d_y = mu, mu_yaw, d_x, d_y
        self._weights, self._eps, self._f_z_max = w, eps, f_z_max

        self._A_foot = _paper_foot_matrix(mu, mu_yaw, d_x, d_y)  # Eq 29
        self._A_foot.setflags(write=False)
        self._double_box = (
            (d_x, d_y) if double_support_box is None else _box(double_support_box, d_x, d_y)
        )
        A_double = _paper_foot_matrix(mu, mu_yaw, *self._double_box)  # both feet support
        A_double.setflags(write=False)
        self._C1 = np.diag(w)  # Eq 26
        eye6 = np.eye(6)
        self._C2 = {  # Eq 27 and its single-support replacements, keyed by (support_R, L)
            (True, True): np.block([[eye6, -eye6], [-eye6, eye6]]),
            (True, False): np.diag(np.r_[np.zeros(6), np.ones(6)]),
            (False, True): np.diag(np.r_[np.ones(6), np.zeros(6)]),
            (False, False): np.zeros((12, 12)),  # no support: f_A = 0, J_sub = 0
        }
        if paper_sub:
            self._C2[True, False] = self._C2[False, True] = self._C2[True, True]
        # Eq 29's A' per support phase (the ZMP box of double support may be smaller)
        self._A_phase = {key: self._A_foot for key in self._C2}
        self._A_phase[True, True] = A_double
        # The previous active set (rows of the supporting feet's limits) per support phase.
        self._guess = {key: np.zeros(24, dtype=np.bool_) for key in self._C2}

        # Preallocated work arrays (written by the kernel).
        self._K = np.zeros((6, 12))
        self._A = np.zeros((24, 12))
        self._b = np.zeros(24)
        self._lb = np.full(24, -np.inf)
        self._f0 = np.zeros(12)
        self._Q = np.zeros((12, 12))
        self._c0 = np.zeros(12)
        self._lam = np.zeros(24)
        self._diag = np.zeros(3)
        self._build_program()

        self.num_solves = 0
        self.num_failures = 0
        self._stats = dict.fromkeys(("no_support", "guess", "active_set", "clarabel"), 0)
        self.last_info: FootWrenchInfo | None = None

    def _build_program(self) -> None:
        """Build the program (quadratic cost + one 24-row linear constraint, placeholder data)
        and the Clarabel solver with its options, once.
        """
        self._prog = MathematicalProgram()
        self._df = self._prog.NewContinuousVariables(12, "df_A")
        self._cost = self._prog.AddQuadraticCost(
            np.eye(12), np.zeros(12), 0.0, self._df, is_convex=True
        )
        self._A[:12, :6] = self._A_foot
        self._A[12:, 6:] = self._A_foot
        self._limits = self._prog.AddLinearConstraint(self._A, self._lb, self._b, self._df)
        self._solver = ClarabelSolver()
        if not (self._solver.available() and self._solver.enabled()):
            raise RuntimeError("ClarabelSolver is not available in this Drake build")
        self._options = SolverOptions()
        for key in ("tol_gap_abs", "tol_gap_rel", "tol_feas"):
            self._options.SetOption(ClarabelSolver.id(), key, self._SOLVER_TOLERANCE)

    mu = property(lambda self: self._mu, doc="Friction coefficient mu (Eq 18) [-].")
    mu_yaw = property(lambda self: self._mu_yaw, doc="Yaw friction mu' (Eq 19) [m].")
    d_x = property(lambda self: self._d_x, doc="Half sole length (Eq 21) [m].")
    d_y = property(lambda self: self._d_y, doc="Half sole width (Eq 20) [m].")
    double_support_box = property(
        lambda self: self._double_box, doc="(d_x, d_y) of the ZMP box in double support [m]."
    )
    weights = property(lambda self: self._weights, doc="C1 diagonal w1..w6 (Eq 26).")
    eps = property(lambda self: self._eps, doc="Weight of J_sub (Eq 24) [-].")
    f_z_max = property(lambda self: self._f_z_max, doc="Normal-force bound z (Eq 33) [N].")

    @property
    def program(self) -> MathematicalProgram:
        """Return the MathematicalProgram (built once; for inspection, do not modify)."""
        return self._prog

    def solver_stats(self) -> dict[str, int]:
        """Return how the solves so far were answered: "no_support" (f_A = 0), "guess" (the
        previous active set certified), "active_set" (the active-set method, certified),
        "clarabel" (the program solved by Clarabel; its failures are ``num_failures``).
        """
        return dict(self._stats)

    def solve(
        self, u_star, r_R, r_L, support_R, support_L, R_WR=None, R_WL=None, weights=None
    ) -> np.ndarray:
        """Return f_A (12,) = [f_R, n_R, f_L, n_L] [N, N m], world, n about the foot centers.

        u_star: u_E* (6,) [N, N m] about the COM, world (Eq 16); r_R, r_L: foot centers
        relative to the COM (3,) [m], world; support_R/L: bool (z = f_z_max if True, else 0;
        Eqs 33-34); R_WR, R_WL: foot rotations (3, 3), identity if None; weights: this solve's
        C1 diagonal (6,) > 0 (Eq 26), the built one if None. A swing foot's wrench is exactly
        zero. Diagnostics go to ``last_info``.
        """
        w = self._weights if weights is None else _positive_weights(weights)
        args = (
            _fast_array(u_star, (6,)),
            _fast_array(r_R, (3,)),
            _fast_array(r_L, (3,)),
            support_R if type(support_R) is bool else None,
            support_L if type(support_L) is bool else None,
            _EYE3 if R_WR is None else _fast_array(R_WR, (3, 3)),
            _EYE3 if R_WL is None else _fast_array(R_WL, (3, 3)),
        )
        check = True
        if any(a is None for a in args):  # validate one by one (raises on bad input)
            args = self._checked_inputs(u_star, r_R, r_L, support_R, support_L, R_WR, R_WL)
            check = False
        key = (args[3], args[4])
        f_A, wrench = np.empty(12), np.empty(6)
        kernel_args = (
            self._A_phase[key], w, self._eps, self._f_z_max, self._C2[key], check,
            self.active_set, self._guess[key], self._K, self._A, self._b, self._f0, self._Q,
            self._c0, f_A, self._lam, wrench, self._diag,
        )  # fmt: skip
        code = foot_wrench_kernel(*args, *kernel_args)
        if code == INVALID:  # report which input, as the one-by-one checks do
            args = self._checked_inputs(*args)
            kernel_args = kernel_args[:5] + (False,) + kernel_args[6:]
            code = foot_wrench_kernel(*args, *kernel_args)
        self.num_solves += 1
        if code == NO_SUPPORT:  # every limit reads f_z = 0 => f = n = 0: the unique point
            self._stats["no_support"] += 1
            return self._finish(f_A, wrench, "no_support", success=True, fallback=False)
        if code != NEED_SOLVER:
            self._stats["guess" if code == GUESS else "active_set"] += 1
            return self._finish(f_A, wrench, "active_set", success=True, fallback=False)
        return self._solve_program(args, f_A, wrench, w)

    def _solve_program(self, args, f_A, wrench, w) -> np.ndarray:
        """Update the MathematicalProgram with this tick's data (assembled by the kernel),
        solve it with Clarabel, and on failure use ``fallback_distribution``.
        """
        u, s_R, s_L = args[0], args[3], args[4]
        K, A, b, f0, Q, c0 = self._K, self._A, self._b, self._f0, self._Q, self._c0
        C2 = self._C2[s_R, s_L]
        self._stats["clarabel"] += 1
        # J(f0 + df) = 1/2 df^T Q df + (Q f0 - c0)^T df + J(f0), with J(f0) = eps/2 f0^T C2 f0.
        self._cost.evaluator().UpdateCoefficients(
            Q, Q @ f0 - c0, 0.5 * self._eps * float(f0 @ C2 @ f0), is_convex=True
        )
        self._limits.evaluator().UpdateCoefficients(A, self._lb, b - A @ f0)
        result = self._solver.Solve(self._prog, None, self._options)
        status = _status(result)
        df = result.get_x_val() if result.is_success() else None  # the program's only variables
        if df is not None and np.isfinite(df).all():
            np.add(f0, df, out=f_A)
            if not s_R:  # pinned to zero by its limits; remove the solver's round-off
                f_A[0:6] = 0.0
            if not s_L:
                f_A[6:12] = 0.0
            self._guess[s_R, s_L][:] = False  # the next solve of this phase starts afresh
            diagnostics(K, A, b, u, w, self._eps, C2, f_A, wrench, self._diag)
            return self._finish(f_A, wrench, status, success=True, fallback=False)

        self.num_failures += 1
        _logger.warning(
            "FootWrenchQP: solver failed (%s, %s); using the closed-form fallback "
            "(%d failures in %d solves)",
            result.get_solution_result(),
            status,
            self.num_failures,
            self.num_solves,
        )
        f_A = self.fallback_distribution(*args)
        diagnostics(K, A, b, u, w, self._eps, C2, f_A, wrench, self._diag)
        return self._finish(f_A, wrench, status, success=False, fallback=True)

    @staticmethod
    def _checked_inputs(u_star, r_R, r_L, support_R, support_L, R_WR, R_WL) -> tuple:
        """Return the solve inputs validated and converted (ValueError/TypeError naming the
        first bad one, in the signature's order).
        """
        return (
            np.ascontiguousarray(_vector("u_star", u_star, 6)),
            np.ascontiguousarray(_vector("r_R", r_R, 3)),
            np.ascontiguousarray(_vector("r_L", r_L, 3)),
            _flag("support_R", support_R),
            _flag("support_L", support_L),
            _EYE3 if R_WR is None else np.ascontiguousarray(check_rotation("R_WR", R_WR)),
            _EYE3 if R_WL is None else np.ascontiguousarray(check_rotation("R_WL", R_WL)),
        )

    def fallback_distribution(
        self, u_star, r_R, r_L, support_R, support_L, R_WR=None, R_WL=None
    ) -> np.ndarray:
        """Return a feasible f_A (12,) [N, N m], world: each supporting foot pushes along its
        sole normal, n = 0; the demanded vertical force max(u_z*, 0) is split by the lever rule
        (COM ground projection on the segment between the foot centers), capped at f_z_max.
        """
        u = _vector("u_star", u_star, 6)
        r_R = _vector("r_R", r_R, 3)
        r_L = _vector("r_L", r_L, 3)
        s_R = _flag("support_R", support_R)
        s_L = _flag("support_L", support_L)
        R_WR = _EYE3 if R_WR is None else check_rotation("R_WR", R_WR)
        R_WL = _EYE3 if R_WL is None else check_rotation("R_WL", R_WL)
        demand = max(float(u[2]), 0.0)
        if s_R and s_L:
            d = (r_L - r_R)[:2]
            dd = float(d @ d)
            t = 0.5 if dd < 1e-12 else min(max(float(-r_R[:2] @ d) / dd, 0.0), 1.0)
            shares = (1.0 - t, t)
        else:
            shares = (1.0 if s_R else 0.0, 1.0 if s_L else 0.0)
        f_A = np.zeros(12)
        for k, (share, R_WF) in enumerate(zip(shares, (R_WR, R_WL), strict=True)):
            normal_W = R_WF[:, 2]
            if share == 0.0 or normal_W[2] <= 1e-6:
                continue
            s = min(share * demand / normal_W[2], self._f_z_max)  # foot-frame normal force
            f_A[6 * k : 6 * k + 3] = s * normal_W
        return f_A

    def _finish(self, f_A, wrench, status, *, success, fallback) -> np.ndarray:
        """Record diagnostics of f_A from the kernel's wrench (6,) and self._diag."""
        cost, cost_main, max_violation = self._diag
        self.last_info = FootWrenchInfo(
            wrench=wrench,
            cost=float(cost),
            cost_main=float(cost_main),
            max_violation=float(max_violation),
            status=status,
            success=success,
            used_fallback=fallback,
        )
        return f_A
