"""Impulse-based contact (Eqs 65-84): active points, the impulse problem, its KKT residuals.

The problem (Eqs 66-71). Over one time step h the velocity jumps from v_- to v_+ with
H (v_+ - v_-) = Δf_b + K Δf (Eq 66), Δf_b = h (u - b) the uncontrollable impulse and
K = [J_1^T ... J_m^T] (Eq 65) the transposed world point Jacobians of the m active points
(v_p = J v). The contact impulses minimize

    1/2 Δf^T Q_1 Δf + q_1^T Δf,   Q_1 = K^T H^-1 K (Eq 70),
    q_1 = K^T (v_- + H^-1 Δf_b) + [0; 0; λ K_z^T v_-] (Eq 71),

subject to the exact Coulomb cone ||Δf_t|| <= μ Δf_n (Eqs 69, 82) of every point, taken in
the point's local frame C = (t1, t2, n) about the terrain normal n. At the optimum the cost
gradient Q_1 Δf + q_1 = w is the points' post-impulse velocity J_C v_+ with the normal rows
shifted by the restitution term: the KKT conditions (Eqs 79-84) say w lies in the dual cone
(w_n >= μ ||w_t||) and is complementary to Δf — sticking (w = 0), sliding on the cone
boundary against the slip with w_n = μ ||w_t|| (the velocity-level cone "glides": a sliding
point separates at μ |v_t|), or separating with Δf = 0.

Normal target (restitution and position correction). We write the normal rows of w as
w_n = v_n+ - target with target = max(λ |v_n-|, bias) [m/s] for approaching points
(`normal_target`): for an approaching point without correction this is Eq 83 exactly
(v_n+ + λ v_n- >= 0). Two documented departures: (1) a separating point (v_n- > 0) gets
target = bias rather than -λ v_n-, so the restitution term never lets a point be pulled
into the ground; (2) ``bias`` is the Baumgarte-like position correction of
`penetration_bias`, beta (depth - slop) / h: a point deeper than the slop must separate at
least that fast, a shallower one may sink at most that fast, so penetration (from the
explicit Euler position update of Eq 45, which moves with the pre-impulse velocity)
converges geometrically to the slop instead of persisting or accumulating. Taking the max
(not the sum) with the restitution speed keeps bounces honest: an impact penetrates at most
2 h |v_n-| (Eq 45), so for λ >= 2 beta the restitution speed dominates and the correction
adds nothing; for smaller λ it is a floor that falls with the depth while the point is
inside, so the point comes to rest at the slop depth without a rebound (tests: plastic
drops settle).

Singular Q_1. With many points (8 per foot box) Q_1 (3m x 3m) has rank <= nv: the impulses
are not unique, v_+ is. We form Q_1 = G^T G with G = L^-1 K_C, L the Cholesky factor of H,
so Q_1 is positive semidefinite by construction, and pass it as a convex quadratic cost to
an interior-point solver, which handles a PSD (singular) Hessian without regularization and
returns a central (evenly distributed) optimal impulse. The problem is scaled before solving
(Q_1 by its largest diagonal entry, q_1 by its largest entry) so the solver's absolute
tolerances are relative to the step's own velocity and impulse scales.

Solver choice (measured during this module's development with Drake 1.51.1
Python bindings, on a shared 2-core machine (timings +-50 % with its load); sliding problems
from the real models: the box on 4 corners, the biped on 8 sole corners, nv = 26):
- Clarabel (interior point, exact second-order cones), this module's scaled program:
  8-12 iterations, 160-310 us (box) and 410-720 us (biped); v_+ relative error 1e-6 / 2e-6
  against a 1e-12-tolerance solve; cone and complementarity residuals <= 1e-11.
- SCS (first-order, exact cones), same program: 95 us (box), 190 us (biped), but v_+
  relative error 2e-5 / 8e-4 and cone violations ~1e-7 relative: less accurate.
- Moby and UnrevisedLemke LCP (a 4-sided friction pyramid, Anitescu-Potra form, as with
  the paper's ref. [22]): 90 / 32 us (box), 530 / 64 us (biped) with the program rebuilt per
  solve, but a different model: the pyramid (sum of 4 edge impulses <= mu f_n) is inscribed
  in the cone of Eq 69, so friction is up to 29 % too weak along its diagonals and biased
  toward its edges (the slide direction turns), and the LCP has no gliding; v_+ differed
  from the exact-cone solution by 50-80 % of its size in these slides. Excluded: the issue
  asks for the exact cone.
Clarabel is therefore the solver (accuracy first). Programs are built once per number of
active points and only the cost coefficients are updated per step: building one costs
50-150 us, a third to a half of a solve, so caching pays. A cheaper exact shortcut comes
first: the "all sticking" guess of `ImpulseSolver._stick` (two small linear solves,
~40-60 us for 8 points), accepted only when it satisfies the KKT conditions; it is the
common case of a robot standing or walking without slip (every step of the standing
benchmark, benchmarks/plant.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.solvers import ClarabelSolver, MathematicalProgram, SolverOptions

__all__ = [
    "ImpulseResult",
    "ImpulseSolver",
    "contact_frames",
    "contact_geometry",
    "kkt_residuals",
    "normal_target",
    "penetration_bias",
    "solve_impulse",
]


def contact_frames(n_W: np.ndarray) -> np.ndarray:
    """Return R_WC (m,3,3): per point the columns (t1, t2, n) of its local contact frame in W."""
    n = np.asarray(n_W, dtype=float).reshape(-1, 3)
    # t1: the world x axis (or y when n is near x) projected onto the tangent plane;
    # for n = +z this is the world frame itself.
    e = np.zeros_like(n)
    near_x = np.abs(n[:, 0]) > 0.9
    e[~near_x, 0] = 1.0
    e[near_x, 1] = 1.0
    t1 = e - np.sum(e * n, axis=1, keepdims=True) * n
    t1 /= np.sqrt(np.sum(t1 * t1, axis=1, keepdims=True))
    R = np.empty((n.shape[0], 3, 3))
    R[:, :, 0] = t1
    R[:, 0, 1] = n[:, 1] * t1[:, 2] - n[:, 2] * t1[:, 1]  # t2 = n x t1
    R[:, 1, 1] = n[:, 2] * t1[:, 0] - n[:, 0] * t1[:, 2]
    R[:, 2, 1] = n[:, 0] * t1[:, 1] - n[:, 1] * t1[:, 0]
    R[:, :, 2] = n
    return R


def contact_geometry(terrain, centers_W, radius) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return (phi (m,) [m], n_W (m,3), p_WC (m,3) [m]) of candidate points vs the terrain.

    centers_W are box vertices (radius 0) or sphere centers; the contact point p_WC is the
    sphere's point closest to the terrain, center - radius * n, and phi its signed distance
    (<= 0: active).
    """
    centers_W = np.asarray(centers_W, dtype=float).reshape(-1, 3)
    radius = np.asarray(radius, dtype=float).reshape(-1)
    phi_c, n_W = terrain.phi_and_normal(centers_W)
    return phi_c - radius, n_W, centers_W - radius[:, None] * n_W


def penetration_bias(
    phi: np.ndarray, time_step: float, beta: float = 0.1, slop: float = 1e-4
) -> np.ndarray:
    """Return the position-correction speed floor beta (depth - slop) / h (m,) [m/s].

    depth = -phi. For points deeper than the slop this is a minimum separation speed; for
    shallower ones it is negative, the fastest they may still sink, so every loaded point
    converges to depth = slop: the floor is affine in the depth (no dead band), hence
    consistent with a rigid body's motion, and resting points stay active (no chatter).
    beta in [0, 0.25]: with Eq 45's one-step lag the depth error e = depth - slop obeys
    e_{k+1} = e_k - beta e_{k-1}, which decays without overshoot for beta <= 1/4
    (beta = 0.1: by ~11 % per step).
    """
    return (beta / time_step) * (-np.asarray(phi, dtype=float) - slop)


def normal_target(vn_minus: np.ndarray, restitution: float, bias=None) -> np.ndarray:
    """Return the separation speed bound (m,) [m/s] of Eq 83 with the position correction.

    target = max(λ |v_n-|, bias) for approaching points (v_n- < 0) when λ > 0, else bias
    (zero if None): for an approaching point without correction, Eq 83 exactly.
    """
    vn = np.asarray(vn_minus, dtype=float)
    b = np.zeros_like(vn) if bias is None else np.asarray(bias, dtype=float)
    if restitution == 0.0:
        return b.copy()
    return np.where(vn < 0.0, np.maximum(-restitution * vn, b), b)


@dataclass(frozen=True)
class ImpulseResult:
    """The solution of one impulse problem (Eqs 68-71)."""

    impulse_W: np.ndarray  # (m,3) [N s] contact impulses Δf in W
    impulse_C: np.ndarray  # (m,3) [N s] the same in the local frames (t1, t2, n)
    v_plus: np.ndarray  # (nv,) post-impulse velocity (Eq 66)
    target: np.ndarray  # (m,) [m/s] the normal separation speed bound used
    method: str  # "none" (no points / no load), "stick" (exact linear shortcut), "clarabel"
    iterations: int  # interior-point iterations (0 for the shortcuts)


_RETRY_STATUSES = ("AlmostSolved", "MaxIterations", "NumericalError", "InsufficientProgress")


class ImpulseSolver:
    """The contact impulse problem (Eqs 68-71) with the exact cone (Eq 69), via Clarabel.

    friction μ >= 0, restitution λ in [0, 1]. One Drake `MathematicalProgram` is built per
    number of active points and reused. ``stick_shortcut``: try the all-sticking solution
    first and accept it only if it is KKT-optimal (see `solve`). ``max_iterations``,
    ``tolerance``: Clarabel's max_iter and its gap/feasibility tolerances (on the scaled
    problem).
    """

    def __init__(
        self,
        friction: float,
        restitution: float,
        *,
        stick_shortcut: bool = True,
        max_iterations: int = 100,
        tolerance: float = 1e-8,
    ):
        self.friction = _check_friction(friction)
        self.restitution = _check_restitution(restitution)
        if isinstance(max_iterations, bool) or not isinstance(max_iterations, (int, np.integer)):
            raise TypeError(f"max_iterations must be an int, got {type(max_iterations).__name__}")
        if max_iterations < 1:
            raise ValueError(f"max_iterations must be >= 1, got {max_iterations}")
        tolerance = float(tolerance)
        if not (0.0 < tolerance < 1e-2):
            raise ValueError(f"tolerance must be in (0, 1e-2), got {tolerance}")
        self.stick_shortcut = bool(stick_shortcut)
        self._solver = ClarabelSolver()
        if not self._solver.available():  # pragma: no cover - Clarabel ships with Drake
            raise RuntimeError("Drake's Clarabel solver is not available")
        self._options = self._make_options(int(max_iterations), tolerance, retry=False)
        self._retry_options = self._make_options(4 * int(max_iterations), tolerance, retry=True)
        self._dim = 3 if self.friction > 0.0 else 1  # μ = 0: normal impulses only
        mu = self.friction * (1.0 + 1e-9)  # the cone (Eq 69) to 1e-9 relative
        self._cone_row = np.array([1.0, 1.0, -mu * mu])  # (f f) . row = |f_t|^2 - mu^2 f_n^2
        self._mu_dual = self.friction * (1.0 - 1e-9)
        self._offsets = {1: np.arange(1), 3: np.arange(3)}
        self._programs: dict[int, tuple] = {}
        self._eyes: dict[int, np.ndarray] = {}
        self.num_clarabel = 0  # number of interior-point solves so far
        self.num_stick = 0  # number of accepted all-sticking shortcuts so far

    def _make_options(self, max_iter: int, tol: float, retry: bool) -> SolverOptions:
        opts = SolverOptions()
        sid = self._solver.id()
        opts.SetOption(sid, "max_iter", max_iter)
        for key in ("tol_gap_abs", "tol_gap_rel", "tol_feas"):
            opts.SetOption(sid, key, tol)
        if retry:  # the fallback after a numerical failure: stronger static regularization
            opts.SetOption(sid, "static_regularization_constant", 1e-7)
        return opts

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

    def solve(self, H, J, n_W, v_minus, dfb, bias=None) -> ImpulseResult:
        """Return the impulses (world and local, [N s]) and v_+ of Eqs 66-71 for m points.

        H (nv,nv) SPD; J (m,3,nv) world point Jacobians; n_W (m,3) unit normals; v_minus,
        dfb (nv,) [N s]; bias (m,) >= 0 [m/s] or None (see `penetration_bias`). Raises
        ValueError on bad input and RuntimeError naming Clarabel's status if it fails.
        """
        H, J, n_W, v_minus, dfb, bias = _check_problem(H, J, n_W, v_minus, dfb, bias)
        return self._solve(H, J, n_W, v_minus, dfb, bias)

    def _solve(self, H, J, n_W, v_minus, dfb, bias) -> ImpulseResult:
        """`solve` without input validation (the plant's hot path)."""
        m = J.shape[0]
        if m == 0:
            z3 = np.zeros((0, 3))
            v_free = v_minus + np.linalg.solve(_check_spd(H), dfb)
            return ImpulseResult(z3, z3, v_free, np.zeros(0), "none", 0)
        up = bool((n_W[:, 2] == 1.0).all())  # flat ground: local frames = W
        if up:
            R_WC = None
            J_C = J
        else:
            R_WC = contact_frames(n_W)
            J_C = np.einsum("mia,mib->mab", R_WC, J)  # (m,3,nv): rows t1, t2, n of each point
        if self.restitution > 0.0:
            target = normal_target(J_C[:, 2, :] @ v_minus, self.restitution, bias)
        else:
            target = np.zeros(m) if bias is None else bias  # Eq 83 with lambda = 0
        d = self._dim
        rows = J_C.reshape(3 * m, -1) if d == 3 else J_C[:, 2, :]  # K_C^T: Eq 65, local axes
        # One factorization for H^-1 K_C and H^-1 dfb (numpy's fixed cost per call dominates)
        X = np.linalg.solve(_check_spd(H), np.column_stack([rows.T, dfb]))
        HK = X[:, :-1]
        v_free = v_minus + X[:, -1]
        q = rows @ v_free  # Eq 71 ...
        q[d - 1 :: d] -= target  # ... with the normal target (restitution + correction)
        f = None
        method = "clarabel"
        iterations = 0
        if self.stick_shortcut:
            Q = rows @ HK  # Q_1 (Eq 70); symmetric PSD up to rounding, enough for a guess
            f = self._stick(Q, q, m, d)
            if f is not None:
                method = "stick"
                self.num_stick += 1
        if f is None:
            f, iterations = self._clarabel(H, rows, q, m, d)
        v_plus = v_free + HK @ f  # Eq 66
        if d == 3:
            f_C = f.reshape(m, 3)
        else:
            f_C = np.zeros((m, 3))
            f_C[:, 2] = f
        f_W = f_C if up else np.einsum("mij,mj->mi", R_WC, f_C)
        return ImpulseResult(f_W, f_C, v_plus, target, method, iterations)

    def _stick(self, Q, q, m, d):
        """Return impulses f if "stick or separate" is KKT-optimal, else None (Clarabel then).

        Guess: every point of a set S sticks (w_i = 0), the others separate (f_i = 0).
        Q_1 is singular, so the sticking impulses are a family f* + null(Q_1) (internal
        forces between points): we take (Q_SS + eps D) f_S = -q_S, eps = 1e-11 max diag Q_1,
        D diagonal, plus up to two steps of iterative refinement, which converge to the
        D-weighted minimum-norm member (null-space pollution ~1e-5 relative from
        rounding / eps). First S = all points and D = I (no internal squeezing); points that
        come out with f_n <= 0 leave S (they separate) and S is solved again (at most 3
        times); if a point of S leaves its cone, once more with D_i = 1 / f_n,i (tangential
        shares proportional to the normal loads, as friction needs when loads are uneven).
        Accepted only when |w_S| <= 1e-8 |q|_max (the interior-point tolerance), every f_i
        of S lies in its cone (Eq 69, to 1e-9 relative) with f_n > 0 and every separating
        point has w in the dual cone (w_n >= mu |w_t| - 1e-8 |q|_max): then f and w satisfy
        Eqs 79-84 point by point, so f is optimal (the problem is convex). Otherwise (a
        sliding point, or sticking loads that the weighted minimum-norm choices spread
        outside a cone, common when a foot's center of pressure nears a corner) the
        interior-point solver decides.
        """
        eps = 1e-11 * Q.diagonal().max()
        tol = 1e-8 * abs(q).max()
        S = np.arange(m)
        for _ in range(4):
            cols = (S[:, None] * d + self._offsets[d]).ravel()
            Q_S = Q[np.ix_(cols, cols)] if S.size < m else Q
            q_S = q[cols] if S.size < m else q
            f_S = self._weighted_solve(Q_S, q_S, eps * self._eye(cols.size), tol)
            if f_S is None:
                return None
            F = f_S.reshape(-1, d)
            fn = F[:, d - 1]
            if not (fn > 0.0).all():
                S = S[fn > 0.0]  # these points separate: drop them and solve again
                if S.size == 0:
                    return None
                continue
            if d == 3 and not ((F * F) @ self._cone_row <= 0.0).all():
                weights = np.repeat(fn.max() / fn, 3)
                f_S = self._weighted_solve(Q_S, q_S, np.diag(eps * weights), tol)
                if f_S is None:
                    return None
                F = f_S.reshape(-1, 3)
                if not ((F[:, 2] > 0.0).all() and ((F * F) @ self._cone_row <= 0.0).all()):
                    return None  # friction saturated: sliding, a job for the cone solver
            f = np.zeros(d * m)
            f[cols] = f_S
            if S.size < m:  # separating points: w in the dual cone
                W = (Q[:, cols] @ f_S + q).reshape(m, d)
                out = np.ones(m, dtype=bool)
                out[S] = False
                W = W[out]
                wn = W[:, d - 1]
                if d == 3:
                    slack = wn - self._mu_dual * np.sqrt(W[:, 0] ** 2 + W[:, 1] ** 2)
                else:
                    slack = wn
                if not (slack >= -tol).all():
                    return None
            return f
        return None

    def _weighted_solve(self, Q, q, E, tol):
        """Return f with |Q f + q| <= tol via (Q + E) f = -q and refinement, or None."""
        Qe = Q + E
        f = np.linalg.solve(Qe, -q)
        for k in range(3):
            w = Q @ f + q
            if abs(w).max() <= tol:
                return f
            if k < 2:
                f -= np.linalg.solve(Qe, w)
        return None

    def _eye(self, k: int) -> np.ndarray:
        eye = self._eyes.get(k)
        if eye is None:
            eye = self._eyes[k] = np.eye(k)
        return eye

    def _clarabel(self, H, rows, q, m, d):
        """Return (f (d m,), iterations) from Clarabel on the scaled problem, or raise."""
        G = np.linalg.solve(_cholesky(H), rows.T)  # Q_1 = G^T G: exactly PSD for the solver
        Q = G.T @ G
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
        if not result.is_success():
            raise RuntimeError(
                f"contact impulse problem ({m} points) not solved: Clarabel status {status} "
                f"({result.get_solution_result().name}) after {iterations} iterations"
            )
        return result.GetSolution(z) * (sq / sQ), iterations


def solve_impulse(H, J, n_W, v_minus, dfb, friction, restitution, bias=None) -> ImpulseResult:
    """Return the `ImpulseResult` of Eqs 66-71 (one-off; reuse an `ImpulseSolver` per run)."""
    return ImpulseSolver(friction, restitution).solve(H, J, n_W, v_minus, dfb, bias)


def kkt_residuals(
    J, n_W, v_minus, v_plus, impulse_W, friction, restitution, bias=None, H=None, dfb=None
) -> dict[str, float]:
    """Return the worst residual of each KKT condition (Eqs 79-84; Eq 66 if H, dfb given).

    With f = (f_t, f_n) the local impulse [N s] and w = (v_t, v_n+ - target) [m/s] (see the
    module docstring), per point:
      eq79  max(||f_t|| - μ f_n, 0)            cone (erratum: μ f_n >= |f_t|)  [N s]
      eq80  max(f_t . v_t, 0)                  friction opposes the slip       [N s m/s]
      eq81  |(μ f_n - ||f_t||) ||v_t|||        a slipping point is on the cone  [N s m/s]
      eq82  max(-f_n, 0)                       no pulling                       [N s]
      eq83  max(-w_n, 0)                       separation speed >= target       [m/s]
      eq84  max(|f . w|, μ ||v_t|| - w_n)      both cases of Eq 84 at once: f_n w_n = 0
                                               when sticking, w_n >= μ||v_t|| always
      eq66  max |H (v+ - v-) - dfb - K f|      impulse-momentum (Eq 66)         [N s]
    """
    J = np.asarray(J, dtype=float)
    m = J.shape[0]
    out = dict.fromkeys(("eq79", "eq80", "eq81", "eq82", "eq83", "eq84"), 0.0)
    impulse_W = np.asarray(impulse_W, dtype=float).reshape(m, 3)
    v_minus = np.asarray(v_minus, dtype=float)
    v_plus = np.asarray(v_plus, dtype=float)
    if H is not None and dfb is not None:
        K_f = np.einsum("mia,mi->a", J, impulse_W)
        res = np.asarray(H) @ (v_plus - v_minus) - np.asarray(dfb) - K_f
        out["eq66"] = float(np.abs(res).max())
    if m == 0:
        return out
    mu = _check_friction(friction)
    R_WC = contact_frames(n_W)
    J_C = np.einsum("mia,mib->mab", R_WC, J)
    f = np.einsum("mij,mi->mj", R_WC, impulse_W)
    target = normal_target(J_C[:, 2, :] @ v_minus, _check_restitution(restitution), bias)
    w = J_C @ v_plus
    w[:, 2] -= target
    ft = np.hypot(f[:, 0], f[:, 1])
    vt = np.hypot(w[:, 0], w[:, 1])
    out["eq79"] = float(np.max(np.maximum(ft - mu * f[:, 2], 0.0)))
    out["eq80"] = float(np.max(np.maximum(np.sum(f[:, :2] * w[:, :2], axis=1), 0.0)))
    out["eq81"] = float(np.max(np.abs((mu * f[:, 2] - ft) * vt)))
    out["eq82"] = float(np.max(np.maximum(-f[:, 2], 0.0)))
    out["eq83"] = float(np.max(np.maximum(-w[:, 2], 0.0)))
    comp = np.abs(np.sum(f * w, axis=1))
    out["eq84"] = float(np.max(np.maximum(comp, mu * vt - w[:, 2])))
    return out


# ---------------------------------------------------------------------- helpers
def _check_friction(mu) -> float:
    if isinstance(mu, bool) or not isinstance(mu, (int, float, np.integer, np.floating)):
        raise TypeError(f"friction must be a real number, got {type(mu).__name__}")
    mu = float(mu)
    if not np.isfinite(mu) or mu < 0.0:
        raise ValueError(f"friction coefficient must be finite and >= 0, got {mu}")
    return mu


def _check_restitution(lam) -> float:
    if isinstance(lam, bool) or not isinstance(lam, (int, float, np.integer, np.floating)):
        raise TypeError(f"restitution must be a real number, got {type(lam).__name__}")
    lam = float(lam)
    if not (0.0 <= lam <= 1.0):
        raise ValueError(f"restitution must be in [0, 1], got {lam}")
    return lam


def _check_spd(H: np.ndarray) -> np.ndarray:
    """Return H, raising ValueError if it is not positive definite (a cheap necessary test).

    The full test is Cholesky (`_cholesky`); on the hot path a positive diagonal catches
    what a broken or exploded state produces, and a singular H still fails in the solve.
    """
    if not (H.diagonal() > 0.0).all():
        raise ValueError("H must be symmetric positive definite (non-positive diagonal)")
    return H


def _cholesky(H: np.ndarray) -> np.ndarray:
    try:
        return np.linalg.cholesky(H)
    except np.linalg.LinAlgError:
        raise ValueError("H must be symmetric positive definite (Cholesky failed)") from None


def _check_problem(H, J, n_W, v_minus, dfb, bias):
    """Validate and convert the inputs of `ImpulseSolver.solve`; raise ValueError naming them."""
    H = np.asarray(H, dtype=float)
    if H.ndim != 2 or H.shape[0] != H.shape[1]:
        raise ValueError(f"H must be a square matrix, got shape {H.shape}")
    nv = H.shape[0]
    J = np.asarray(J, dtype=float)
    if J.ndim != 3 or J.shape[1:] != (3, nv):
        raise ValueError(f"J must have shape (m, 3, {nv}), got {J.shape}")
    m = J.shape[0]
    n_W = np.asarray(n_W, dtype=float).reshape(-1, 3) if m else np.zeros((0, 3))
    if n_W.shape != (m, 3):
        raise ValueError(f"n_W must have shape ({m}, 3), got {n_W.shape}")
    v_minus = np.asarray(v_minus, dtype=float)
    dfb = np.asarray(dfb, dtype=float)
    for name, arr in (("v_minus", v_minus), ("dfb", dfb)):
        if arr.shape != (nv,):
            raise ValueError(f"{name} must have shape ({nv},), got {arr.shape}")
    for name, arr in (("H", H), ("J", J), ("n_W", n_W), ("v_minus", v_minus), ("dfb", dfb)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be finite (found NaN or inf)")
    if not np.allclose(H, H.T, rtol=1e-10, atol=1e-12 * np.abs(H).max()):
        raise ValueError("H must be symmetric")
    _cholesky(H)
    if m and np.abs(np.linalg.norm(n_W, axis=1) - 1.0).max() > 1e-9:
        raise ValueError("n_W rows must be unit vectors")
    if bias is not None:
        bias = np.asarray(bias, dtype=float)
        if bias.shape != (m,) or not np.all(np.isfinite(bias)) or np.any(bias < 0.0):
            raise ValueError(f"bias must be finite, >= 0, of shape ({m},)")
    return H, J, n_W, v_minus, dfb, bias
