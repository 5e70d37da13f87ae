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
are not unique, v_+ is. The internal forces between points of one rigid link (the null
space of Q_1) are free; a solution is any member of the optimal family that meets the
conditions below.

Solution: exact shortcuts first, each accepted only when it certifies the KKT conditions
(Eqs 79-84, exact cone) to the relative tolerance ``tolerance`` (1e-8) of the step's
velocity scale |q_1|_max; only if none does, the interior-point solver Clarabel.

1. Stick or separate (`ImpulseSolver._stick`): every point of a set S sticks, the others
   separate, with the regularized least-norm sticking impulses of Q_1 (details there). It
   solves every step of a standing biped, and 86 % / 54 % of the contact steps of 3 s of
   the default walk (3072 steps) with the controllers of two development snapshots.

2. Active set on the twist form (`ImpulseSolver._rescue`, when the points' rigid groups —
   the robot's links — are given). The impulses act on the robot only through each link's
   wrench: with V_g = [omega; v_c] the twist of link g about the mean c_g of its points and
   G (3m, 6 n_g) the points' rows w_i = G_i V - target_i e_n in their local frames
   (`point_twist_rows`), Q_1 = G Λ G^T with Λ the links' Delassus operator (6 n_g square:
   12 for two feet against nv = 26). When the points pin every link (N = G^T G
   invertible: 3 or more non-collinear points per link), P = N^-1 G^T gives Λ = P Q_1 P^T
   and V_free = P (q_1 + target e_n) from the shortcut's own Q_1, q_1 (no new
   factorization of H). Its first guess "all stick" is the least-squares V of G V = target
   e_n, W = Λ^-1 (V - V_free), and the least-norm distribution f = G N^-1 W of that wrench
   over the points: unlike the regularized solve of step 1 it has no null-space pollution
   (which the depth-dependent correction on a slightly tilted sole, not quite a rigid
   motion, otherwise produces), and one reweighting pass fits uneven loads (rule 1:
   tangential shares proportional to the normal loads; rule 2 if a load comes out
   negative: those points carry nothing). Further guesses (``max_active_set`` > 1) mix
   modes — stick (w = 0), slide along a direction d (Δf = Δf_n (-μ d, 1) on the cone
   boundary with w_n = μ d . w_t), separate — from the violated conditions: a negative
   normal impulse separates the point, a sticking impulse outside its cone slides against
   it (a whole link whose total friction exceeds its total load slides as one), a
   separated point that would penetrate sticks and one that would slide slides along w_t,
   a sliding point follows its slip (secant steps on the slip angle), and a residual of
   the sticking equations slides the point nearest its friction limit. A guess's V is the
   least-squares solution of its equations when they pin the links, else the free
   directions follow the dynamics (penalty `_PENALTY` with `_REFINE` multiplier
   refinements). Step 2 runs only when step 1's all-point solve was "plausible" (its
   impulses no larger than the step's velocities ask for, `_PLAUSIBLE`): on the walk, the
   failures it can certify. Measured on those walks (their recorded steps solved again):
   step 2 certifies 163 of the 441 steps step 1 misses on the first (130 with the
   all-stick guess alone) and 850 of 1405 on the second, so 91.0 % / 82.0 % of the contact
   steps need no Clarabel (85.6 % / 54.3 % before), and the plant step (dynamics memoized,
   as in the walk) takes 188 / 223 us instead of 215 / 285 us.

   Acceptance (`_certify`, `_stick_certified`): point by point, f in the cone
   (||f_t|| <= μ f_n to 1e-9 relative, f_n >= 0), w in the dual cone (w_n - μ ||w_t|| >=
   -tol), complementarity |f . w| <= tol |f|_max and friction against the slip (f_t . w_t
   <= tol |f|_max), tol = ``tolerance`` |q_1|_max: as tight as Clarabel's own solutions at
   its default tolerance (measured on the walk: dual-cone violations <= 1.1e-9,
   complementarity <= 3.9e-9 in these units). Then f is optimal (the problem is convex);
   v_+ follows from f (Eq 66 to rounding).

3. Clarabel (interior point, exact second-order cones) on Eqs 69-71 with Q_1 = G^T G,
   G = L^-1 K_C (L the Cholesky factor of H), positive semidefinite by construction: the
   solver handles the singular Q_1 without regularization and returns a central (evenly
   distributed) optimal impulse. The problem is scaled before solving (Q_1 by its largest
   diagonal entry, q_1 by its largest entry) so the solver's absolute tolerances are
   relative to the step's own velocity and impulse scales. Programs are built once per
   number of active points (50-150 us each) and only the cost is updated per step. Tried
   and not kept: the velocity (dual) form, n_V variables and the impulses as dual
   variables: no faster here (275 vs 306 us on walk steps) and its impulses, hence v_+
   from Eq 66, less accurate (v_+ error up to 2e-3 relative at tolerance 1e-8 against
   5.7e-5 for this form).

Solver choice (measured during this module's development with Drake 1.51.1 Python bindings,
on a shared 2-core machine, timings +-50 % with its load; sliding problems from the real
models: the box on 4 corners, the biped on 8 sole corners, nv = 26):
- Clarabel, impulse form: 8-12 iterations, 160-310 us (box) and 410-720 us (biped); v_+
  relative error 1e-6 / 2e-6 against a 1e-12-tolerance solve; residuals <= 1e-11.
- SCS (first-order, exact cones), same program: 95 us (box), 190 us (biped), but v_+
  relative error 2e-5 / 8e-4 and cone violations ~1e-7 relative: less accurate.
- Moby and UnrevisedLemke LCP (a 4-sided friction pyramid, Anitescu-Potra form, as with
  the paper's ref. [22]): 90 / 32 us (box), 530 / 64 us (biped) with the program rebuilt per
  solve, but a different model: the pyramid (sum of 4 edge impulses <= mu f_n) is inscribed
  in the cone of Eq 69, so friction is up to 29 % too weak along its diagonals and biased
  toward its edges (the slide direction turns), and the LCP has no gliding; v_+ differed
  from the exact-cone solution by 50-80 % of its size in these slides. Excluded: the issue
  asks for the exact cone.
Clarabel is therefore the certified fallback (accuracy first); benchmarks/plant.py reports
how often each step above solved a run's contact steps.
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
    "point_twist_rows",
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


def point_twist_rows(r_W: np.ndarray, R_WC: np.ndarray | None = None) -> np.ndarray:
    """Return E (m,3,6): v_p = E V in the points' local frames for a twist V = [omega; v_c].

    r_W (m,3) [m] are the points' offsets from the twist's reference point c (world axes);
    v_p = v_c + omega x r = [-[r x] | I] V (Eq 65), rotated by R_WC^T when given (m,3,3).
    """
    r = np.asarray(r_W, dtype=float).reshape(-1, 3)
    E = (r @ _R_TO_E).reshape(-1, 3, 6) + _E0
    return E if R_WC is None else R_WC.transpose(0, 2, 1) @ E


# E = [-[r x] | I]: -[r x]_ab = eps_abc r_c, an affine map of r (one product for all points).
_EPS = np.zeros((3, 3, 3))
_EPS[0, 1, 2] = _EPS[1, 2, 0] = _EPS[2, 0, 1] = 1.0
_EPS[0, 2, 1] = _EPS[2, 1, 0] = _EPS[1, 0, 2] = -1.0
_R_TO_E = np.zeros((3, 3, 6))
_R_TO_E[:, :, :3] = _EPS.transpose(2, 0, 1)
_R_TO_E = _R_TO_E.reshape(3, 18)
_E0 = np.concatenate([np.zeros((3, 3)), np.eye(3)], axis=1)

_STICK, _SLIDE, _SEPARATE = 0, 1, 2
_PLAUSIBLE = 10.0  # see ImpulseSolver._stick
_PENALTY = 1e6  # penalty weight of unpinned guesses, relative to trace(Λ^-1) / trace(A^T A)
_REFINE = 3  # multiplier refinements of the penalty solution
_RANK_TOL = 1e-10  # relative eigenvalue threshold of the least-squares pseudo-inverse


@dataclass(frozen=True)
class ImpulseResult:
    """The solution of one impulse problem (Eqs 68-71)."""

    impulse_W: np.ndarray  # (m,3) [N s] contact impulses Δf in W
    impulse_C: np.ndarray  # (m,3) [N s] the same in the local frames (t1, t2, n)
    v_plus: np.ndarray  # (nv,) post-impulse velocity (Eq 66)
    target: np.ndarray  # (m,) [m/s] the normal separation speed bound used
    method: str  # "none" (no points / no load), "active_set" (exact), "clarabel"
    iterations: int  # guesses solved (active set) or interior-point iterations (Clarabel)


_RETRY_STATUSES = ("AlmostSolved", "MaxIterations", "NumericalError", "InsufficientProgress")


class ImpulseSolver:
    """The contact impulse problem (Eqs 68-71) with the exact cone (Eq 69).

    friction μ >= 0, restitution λ in [0, 1]. The exact shortcuts first, Clarabel only when
    they do not certify a solution (module docstring): ``stick_shortcut``, the
    stick/separate guess; ``active_set``, the active-set method on the twist form (for
    points whose rigid groups are given to `solve`), ``max_active_set`` the most guesses it
    solves (1: the all-stick guess only). ``tolerance``: the shortcuts' relative KKT
    tolerance and Clarabel's
    gap/feasibility tolerances (on the scaled problem); ``max_iterations``: Clarabel's
    max_iter.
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
    ):
        self.friction = _check_friction(friction)
        self.restitution = _check_restitution(restitution)
        for name, value in (("max_iterations", max_iterations), ("max_active_set", max_active_set)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise TypeError(f"{name} must be an int, got {type(value).__name__}")
            if value < 1:
                raise ValueError(f"{name} must be >= 1, got {value}")
        tolerance = float(tolerance)
        if not (0.0 < tolerance < 1e-2):
            raise ValueError(f"tolerance must be in (0, 1e-2), got {tolerance}")
        self.shortcut = bool(stick_shortcut)
        self.active_set = bool(active_set)
        self.max_active_set = int(max_active_set)
        self.tolerance = tolerance
        self._solver = ClarabelSolver()
        if not self._solver.available():  # pragma: no cover - Clarabel ships with Drake
            raise RuntimeError("Drake's Clarabel solver is not available")
        self._options = self._make_options(int(max_iterations), tolerance, retry=False)
        self._retry_options = self._make_options(4 * int(max_iterations), tolerance, retry=True)
        mu = self.friction
        self._mu_cone = mu * (1.0 + 1e-9)  # the cone (Eq 69) to 1e-9 relative
        self._mu_dual = mu * (1.0 - 1e-9)
        self._cone_row = np.array([1.0, 1.0, -(self._mu_cone**2)])  # (f f) . row = ft^2 - ...
        self._w_factor = 1.0 / max(3.0, 1.0 + np.sqrt(2.0) * mu)  # see _stick_certified
        self._dim = 3 if mu > 0.0 else 1  # μ = 0: normal impulses only
        self._offsets = {1: np.arange(1), 3: np.arange(3)}
        self._programs: dict[int, tuple] = {}
        self._eyes: dict[int, np.ndarray] = {}
        self.num_stick = 0  # number of accepted stick/separate shortcuts so far
        self.num_active_set = 0  # number of problems certified by the active set so far
        self.num_clarabel = 0  # number of interior-point solves so far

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
        motion: J_i = [-[p_i x] | I] S_g) and its position, which enable the active set
        (None: the stick/separate shortcut and Clarabel only). Raises ValueError on bad
        input and RuntimeError naming Clarabel's status if it fails.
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
        up = bool((n_W[:, 2] == 1.0).all())  # flat ground: local frames = W
        if up:
            R_WC = None
            J_C = J
        else:
            R_WC = contact_frames(n_W)
            J_C = R_WC.transpose(0, 2, 1) @ J  # (m,3,nv): rows t1, t2, n of each point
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
        if self.shortcut or self.active_set:
            Q = rows @ HK  # Q_1 (Eq 70); symmetric PSD up to rounding, enough for a guess
            plausible = True
            if self.shortcut:
                f, plausible = self._stick(Q, q, m, d)
                if f is not None:
                    method = "stick"
                    self.num_stick += 1
            if f is None and plausible and self.active_set and d == 3 and groups is not None:
                f, iterations = self._rescue(Q, q, target, groups, p_W, R_WC)
                if f is not None:
                    method = "active_set"
                    f = f.ravel()
                    self.num_active_set += 1
        if f is None:
            f, iterations = self._clarabel(H, rows, q, m, d)
        v_plus = v_free + HK @ f  # Eq 66
        if d == 3:
            f_C = f.reshape(m, 3)
        else:
            f_C = np.zeros((m, 3))
            f_C[:, 2] = f
        f_W = f_C if up else (R_WC @ f_C[:, :, None])[:, :, 0]
        return ImpulseResult(f_W, f_C, v_plus, target, method, iterations)

    def _rescue(self, Q, q, target, groups, p_W, R_WC):
        """Return (f (m,3), guesses) from the active set on the twist form, or (None, n).

        Twists V_g = [omega; v_c] of each group about the mean c_g of its points: G holds
        the points' rows (`point_twist_rows`). When the points pin every group (N = G^T G
        invertible), the twist form follows from Q_1 and q_1 alone: with P = N^-1 G^T,
        Λ = P Q_1 P^T (as Q_1 = G Λ G^T) and V_free = P (q_1 + target e_n) (module
        docstring); otherwise (None, 0): Clarabel decides.
        """
        m = q.shape[0] // 3
        if groups[0] == groups[-1] and (groups == groups[0]).all():
            groups = np.zeros(m, dtype=int)
        else:  # labels 0 .. n_g - 1
            groups = np.unique(groups, return_inverse=True)[1].reshape(-1)
        n_g = int(groups.max()) + 1
        counts = np.bincount(groups, minlength=n_g)
        c = np.zeros((n_g, 3))
        np.add.at(c, groups, p_W)
        c /= np.maximum(counts, 1)[:, None]
        E = point_twist_rows(p_W - c[groups], R_WC)  # (m,3,6)
        if n_g == 1:
            G = E.reshape(3 * m, 6)
        else:
            G = np.zeros((m, 3, n_g, 6))
            G[np.arange(m), :, groups, :] = E
            G = G.reshape(3 * m, 6 * n_g)
        N = G.T @ G
        N_inv = _inverse(N)
        if N_inv is None:
            return None, 0
        P = N_inv @ G.T
        Lam = P @ Q @ P.T
        Lam = 0.5 * (Lam + Lam.T)
        c_stick = np.zeros(3 * m)
        c_stick[2::3] = target
        tol = self.tolerance * float(np.abs(q).max())
        work = _Work(G, Lam, P @ (q + c_stick), target, q, tol, None, groups)
        work.N_inv = N_inv
        return self._active_set(work)

    # ------------------------------------------------------------------ stick / separate
    def _stick(self, Q, q, m, d):
        """Return (f, plausible): impulses if "stick or separate" is KKT-optimal, else None.

        Guess: every point of a set S sticks (w_i = 0), the others separate (f_i = 0).
        Q_1 is singular, so the sticking impulses are a family f* + null(Q_1) (internal
        forces between points): we take (Q_SS + eps D) f_S = -q_S, eps = 1e-11 max diag Q_1,
        D diagonal, plus up to two steps of iterative refinement, which converge to the
        D-weighted minimum-norm member (null-space pollution ~1e-5 relative from
        rounding / eps). First S = all points and D = I (no internal squeezing); points that
        come out with f_n <= 0 leave S (they separate) and S is solved again (at most 3
        times); if a point of S leaves its cone, once more with D_i = 1 / f_n,i (tangential
        shares proportional to the normal loads, as friction needs when loads are uneven).
        Accepted only when |w_S| <= tolerance |q|_max (the interior-point tolerance), every
        f_i of S lies in its cone (Eq 69, to 1e-9 relative) with f_n > 0 and every separating
        point has w in the dual cone (w_n >= mu |w_t| - tolerance |q|_max): then f and w satisfy
        Eqs 79-84 point by point, so f is optimal (the problem is convex). Otherwise (a
        sliding point, or sticking loads that the weighted minimum-norm choices spread
        outside a cone, common when a foot's center of pressure nears a corner) the active
        set or the interior-point solver decides. ``plausible``: the all-points solve met
        the tolerance with |f|_max max diag Q_1 <= _PLAUSIBLE |q|_max, i.e. the sticking
        impulses are of the size the step's velocities ask for (no large internal forces):
        the failures the active set then certifies (module docstring).
        """
        diag_max = float(Q.diagonal().max())
        eps = 1e-11 * diag_max
        q_max = float(np.abs(q).max())
        tol = self.tolerance * q_max
        S = None  # all points
        f_first = None
        for _ in range(4):
            if S is None:
                cols, Q_S, q_S = None, Q, q
            else:
                cols = (S[:, None] * d + self._offsets[d]).ravel()
                Q_S, q_S = Q[np.ix_(cols, cols)], q[cols]
            f_S = self._weighted_solve(Q_S, q_S, eps * self._eye(q_S.size), tol)
            if f_first is None:
                f_first = f_S
                if f_S is None:
                    return None, False
            if f_S is None:
                break
            F = f_S.reshape(-1, d)
            fn = F[:, d - 1]
            if not (fn > 0.0).all():
                S = (np.arange(m) if S is None else S)[fn > 0.0]  # these separate: solve again
                if S.size == 0:
                    break
                continue
            if d == 3 and not ((F * F) @ self._cone_row <= 0.0).all():
                weights = np.repeat(fn.max() / fn, 3)
                f_S = self._weighted_solve(Q_S, q_S, np.diag(eps * weights), tol)
                if f_S is None:
                    break
                F = f_S.reshape(-1, 3)
                if not ((F[:, 2] > 0.0).all() and ((F * F) @ self._cone_row <= 0.0).all()):
                    break  # friction saturated or loads spread badly
            if S is None:
                return f_S, True
            f = np.zeros(d * m)
            f[cols] = f_S
            # separating points: w in the dual cone
            W = (Q[:, cols] @ f_S + q).reshape(m, d)
            out = np.ones(m, dtype=bool)
            out[S] = False
            W = W[out]
            wn = W[:, d - 1]
            if d == 3:
                slack = wn - self._mu_dual * np.sqrt(W[:, 0] ** 2 + W[:, 1] ** 2)
            else:
                slack = wn
            if (slack >= -tol).all():
                return f, True
            break
        return None, bool(np.abs(f_first).max() * diag_max <= _PLAUSIBLE * q_max)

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

    # ------------------------------------------------------------------ active set
    def _active_set(self, work):
        """Return (f (m,3), guesses solved) certified by the KKT conditions, or (None, n).

        work.N_inv is set: the points pin every group (`_rescue`); μ > 0.
        """
        m = work.m
        mode = np.full(m, _STICK)
        d = np.zeros((m, 2))  # slide directions (unit, local tangent axes)
        f, w, W = self._stick_guess(work)  # the common case, lean
        if self._stick_certified(f, w, work.tol):
            return f, 1
        # uneven loads: the same V, W distributed by the loads (one pass: rule 2 if a load is
        # negative, else rule 1; module docstring)
        f2 = self._reweight(work.G, W, f, 2 if f[:, 2].min() < 0.0 else 1)
        if f2 is not f:
            f = f2
            w = (work.q + work.G @ (work.Lam @ (work.G.T @ f.ravel()))).reshape(m, 3)
            if self._stick_certified(f, w, work.tol):
                return f, 1
        if self.max_active_set == 1:
            return None, 1
        ok, mode, d = self._certify(f, w, mode, d, work)
        if ok:  # pragma: no cover - the lean test is sufficient for all-stick
            return f, 1
        seen = [mode.tobytes()]
        prev = None  # (modes, slide angles, slip angles) of the last guess
        for k in range(2, self.max_active_set + 1):
            f = self._guess_solve(work, mode, d)
            w = (work.q + work.G @ (work.Lam @ (work.G.T @ f.ravel()))).reshape(m, 3)
            ok, new_mode, new_d = self._certify(f, w, mode, d, work)
            if ok:
                return f, k
            prev = self._secant(mode, d, w, new_mode, new_d, prev)
            key = new_mode.tobytes()
            if key != mode.tobytes() and key in seen:
                return None, k  # a cycle of guesses: the interior-point solver decides
            seen.append(key)
            mode, d = new_mode, new_d
        return None, self.max_active_set

    @staticmethod
    def _secant(mode, d, w, new_mode, new_d, prev):
        """Speed up slide directions d -> w_t / |w_t| by a secant step on each angle.

        A point sliding in this guess and the last (and in the next) gets the angle where
        the slip angle minus the slide angle, linear through its two values, vanishes
        (the fixed point alone converges linearly, often oscillating). Returns this
        guess's (modes, slide angles, slip angles) for the next call.
        """
        theta = np.arctan2(d[:, 1], d[:, 0])
        slip = np.arctan2(w[:, 1], w[:, 0])
        if prev is not None:
            mode0, theta0, slip0 = prev
            both = (mode == _SLIDE) & (mode0 == _SLIDE) & (new_mode == _SLIDE)
            if both.any():
                g0 = np.angle(np.exp(1j * (slip0 - theta0)))  # wrapped to (-pi, pi]
                g1 = np.angle(np.exp(1j * (slip - theta)))
                dg = g1 - g0
                dt = np.angle(np.exp(1j * (theta - theta0)))
                ok = both & (np.abs(dg) > 1e-12) & (np.abs(g1) < 0.5 * np.pi)
                step = np.where(ok, -g1 * dt / np.where(ok, dg, 1.0), 0.0)
                ok &= np.abs(step) < 0.5 * np.pi
                if ok.any():
                    t_new = theta[ok] + step[ok]
                    new_d[ok] = np.stack([np.cos(t_new), np.sin(t_new)], axis=1)
        return mode, theta, slip

    def _stick_guess(self, work):
        """Return (f, w (m,3), W (6 n_g)) of the all-stick guess (module docstring, step 2).

        The least-squares V of G V = target e_n, W = Λ^-1 (V - V_free), its least-norm
        distribution f = G N^-1 W (N = G^T G), and w = Q_1 f + q_1 from f.
        """
        G = work.G
        V = work.N_inv @ (G.T @ work.c_stick)
        W = work.lam_solve(V - work.V_free)
        y = G @ (work.N_inv @ W)
        w = work.q + G @ (work.Lam @ (G.T @ y))
        return y.reshape(-1, 3), w.reshape(-1, 3), W

    def _stick_certified(self, f, w, tol) -> bool:
        """Return True if all-stick impulses f and velocities w satisfy Eqs 79-84 (lean test).

        f_n >= 0 and ||f_t||^2 <= (μ f_n)^2 (1 + 1e-9)^2 (Eqs 79, 82); then either |w|_max <=
        tol / max(3, 1 + sqrt(2) μ), which bounds the dual-cone violation (Eqs 83, 84) by tol
        and |f . w|, |f_t . w_t| by tol |f|_max, or those conditions themselves (as in
        `_certify`).
        """
        if not f[:, 2].min() >= 0.0:
            return False
        if ((f * f) @ self._cone_row).max() > 0.0:
            return False
        if float(np.abs(w).max()) <= tol * self._w_factor:
            return True
        # the conditions themselves (Eqs 80, 83, 84) when the bound is not met
        tol_f = tol * float(np.abs(f).max())
        if (w[:, 2] - self._mu_dual * np.hypot(w[:, 0], w[:, 1])).min() < -tol:
            return False
        if np.abs(np.sum(f * w, axis=1)).max() > tol_f:
            return False
        return bool(np.sum(f[:, :2] * w[:, :2], axis=1).max() <= tol_f)

    def _guess_solve(self, work, mode, d):
        """Return the impulses f (m,3) of a mode guess (module docstring, step 1)."""
        G, m = work.G, work.m
        stick = mode == _STICK
        slide = mode == _SLIDE
        # f_i = T_i^T y_i and the guess's equations T_i (G_i V - target_i e_n) = 0:
        # stick T = I, slide T = [(-mu d, 1); 0; 0], separate T = 0.
        T = np.zeros((m, 3, 3))
        T[stick] = np.eye(3)
        T[slide, 0, :2] = -self.friction * d[slide]
        T[slide, 0, 2] = 1.0
        A = (T @ G.reshape(m, 3, -1)).reshape(3 * m, -1)
        c = (T[:, :, 2] * work.target[:, None]).ravel()
        N = A.T @ A
        N_inv, rank = _pinv(N)
        Atc = A.T @ c
        if rank == N.shape[0]:  # the equations fix V: their least-squares solution
            V = N_inv @ Atc
            W = work.lam_solve(V - work.V_free)
        else:  # free directions follow the dynamics: penalty + multiplier refinement
            Li = work.lam_inv()
            trace_N = float(np.trace(N))
            if trace_N == 0.0:
                return np.zeros((m, 3))
            rho = _PENALTY * float(np.trace(Li)) / trace_N
            K_inv = np.linalg.inv(Li + rho * N)
            b0 = Li @ work.V_free + rho * Atc
            V = K_inv @ b0
            lam = np.zeros(3 * m)
            for _ in range(_REFINE):
                lam += rho * (c - A @ V)
                V = K_inv @ (b0 + A.T @ lam)
            W = Li @ (V - work.V_free)
        y = A @ (N_inv @ W)  # least-norm distribution of the wrench over the equations
        return (y.reshape(m, 1, 3) @ T)[:, 0, :]

    def _reweight(self, G, W, f, rule):
        """Return the all-stick f redistributed by the normal loads (rule 1 or 2), or f itself.

        The same wrench W (6 n_g) over the same points: rule 1, tangential shares weighted by
        the loads (D_i = (load_i, load_i, 1)); rule 2, and points with negative loads carry
        nothing (D_i = 0), unless the remaining points no longer pin every link.
        """
        fn = f[:, 2]
        load = np.maximum(fn, 0.0) / max(float(np.abs(fn).max()), 1e-300)
        D = np.ones_like(f)
        D[:, :2] = load[:, None]
        if rule == 2:
            D[fn <= 0.0] = 0.0
        DG = D.reshape(-1, 1) * G
        Nw_inv = _inverse(G.T @ DG)  # least D^-1-norm distribution: f = D G N_w^-1 W
        if Nw_inv is None:  # the remaining points cannot carry the wrench
            return f
        return (DG @ (Nw_inv @ W)).reshape(-1, 3)

    def _certify(self, f, w, mode, d, work):
        """Return (KKT holds, next mode guess, next slide directions) (module docstring)."""
        tol = work.tol
        tol_f = tol * max(float(np.abs(f).max()), 1e-300)
        fn = f[:, 2]
        ft = np.hypot(f[:, 0], f[:, 1])
        wn = w[:, 2]
        wt = np.hypot(w[:, 0], w[:, 1])
        stick = mode == _STICK
        slide = mode == _SLIDE
        loaded = stick | slide
        negative = loaded & (fn < 0.0)  # Eq 82
        outside = stick & ~negative & (ft > self._mu_cone * fn)  # Eq 79
        dual = wn - self._mu_dual * wt < -tol  # Eqs 83, 84: w in the dual cone
        comp = np.abs(np.sum(f * w, axis=1)) > tol_f  # Eq 84: complementarity
        comp |= np.sum(f[:, :2] * w[:, :2], axis=1) > tol_f  # Eq 80: friction opposes slip
        if not (negative.any() or outside.any() or dual.any() or comp.any()):
            return True, mode, d
        new_mode = mode.copy()
        new_d = d.copy()
        bad_slide = slide & ~negative & (dual | comp)
        if (negative | outside).any() and self.friction > 0.0:
            # A link whose sticking points need more friction in total than their total
            # load allows (|sum f_t| > mu sum f_n, whatever the distribution) slides.
            g = work.groups[stick]
            n_g = int(work.groups.max()) + 1
            F = [np.bincount(g, f[stick, j], minlength=n_g) for j in range(3)]
            Ft = np.hypot(F[0], F[1])
            over = Ft > self._mu_cone * F[2]
            if over.any():
                # all its sticking points slide against the net friction (one direction:
                # nearly parallel directions would make the load distribution ill-posed)
                pick = stick & over[work.groups]
                net = -np.stack([F[0], F[1]], axis=1) / np.maximum(Ft, 1e-300)[:, None]
                new_mode[pick] = _SLIDE
                new_d[pick] = net[work.groups[pick]]
                self._follow_slip(bad_slide, w, wt, new_mode, new_d, tol)
                return False, new_mode, new_d
        if bad_slide.any():  # first the slip directions (a turned d changes the loads)
            self._follow_slip(bad_slide, w, wt, new_mode, new_d, tol)
            return False, new_mode, new_d
        if negative.any():  # then the normal loads: these points separate
            new_mode[negative] = _SEPARATE
            return False, new_mode, new_d
        changed = bool(outside.any())
        if outside.any():  # sticking impulse outside its cone: slide against it
            new_mode[outside] = _SLIDE
            new_d[outside] = -f[outside, :2] / ft[outside, None]
        separated = (mode == _SEPARATE) & dual
        if separated.any():
            changed = True
            into = separated & (wn < 0.0)  # would penetrate: stick (normal only if mu = 0)
            new_mode[into] = _STICK if self.friction > 0.0 else _SLIDE
            along = separated & ~into  # would slide: slide along w_t
            new_mode[along] = _SLIDE
            new_d[along] = w[along, :2] / wt[along, None]
        if not changed and self.friction > 0.0:
            # only sticking residuals: the guess's equations are not a rigid motion of the
            # link (least-squares residual); its point nearest the friction limit slides
            bad = stick & (dual | comp)
            ratio = np.where(stick & (fn > 0.0), ft / np.maximum(self.friction * fn, 1e-300), -1)
            for g in np.unique(work.groups[bad]):
                on = stick & (work.groups == g)
                pick = on & (ratio >= ratio[on].max() * (1.0 - 1e-3)) & (wt > 0.0)
                new_mode[pick] = _SLIDE  # along its residual slip
                new_d[pick] = w[pick, :2] / wt[pick, None]
        return False, new_mode, new_d

    def _follow_slip(self, which, w, wt, new_mode, new_d, tol) -> None:
        """Sliding guesses follow their slip direction, or stick if the slip vanished."""
        if self.friction == 0.0 or not which.any():
            return
        still = which & (wt <= tol)
        new_mode[still] = _STICK
        turn = which & ~still
        new_d[turn] = w[turn, :2] / wt[turn, None]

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


class _Work:
    """One problem's data and lazily computed factors, shared by the solution steps."""

    __slots__ = (
        "G",
        "Lam",
        "V_free",
        "target",
        "q",
        "tol",
        "m",
        "c_stick",
        "groups",
        "N_inv",
        "_Li",
    )

    def __init__(self, G, Lam, V_free, target, q, tol, Lam_inv, groups):
        self.G = G
        self.Lam = Lam
        self.V_free = V_free
        self.target = target
        self.q = q
        self.tol = tol
        self.m = G.shape[0] // 3
        c = np.zeros(G.shape[0])
        c[2::3] = target
        self.c_stick = c  # all-stick equations: G_i V = target_i e_n
        self.groups = np.zeros(self.m, dtype=int) if groups is None else groups
        self.N_inv = None  # (G^T G)^-1 if known
        self._Li = Lam_inv

    def lam_inv(self) -> np.ndarray:
        if self._Li is None:
            self._Li = np.linalg.inv(self.Lam)
        return self._Li

    def lam_solve(self, rhs: np.ndarray) -> np.ndarray:
        return self._Li @ rhs if self._Li is not None else np.linalg.solve(self.Lam, rhs)


def _is_inverse(N: np.ndarray, N_inv: np.ndarray) -> bool:
    """Return True if N N_inv = I to 1e-9 (N numerically invertible)."""
    check = N @ N_inv
    check.flat[:: N.shape[0] + 1] -= 1.0
    return bool(np.abs(check).max() < 1e-9)


def _inverse(N: np.ndarray) -> np.ndarray | None:
    """Return N^-1 if N is numerically invertible (`_is_inverse`), else None."""
    try:
        N_inv = np.linalg.inv(N)
    except np.linalg.LinAlgError:
        return None
    return N_inv if _is_inverse(N, N_inv) else None


def _pinv(N: np.ndarray) -> tuple[np.ndarray, int]:
    """Return (pseudo-inverse of the PSD N, its numerical rank).

    First `_inverse`; if N is singular, an eigendecomposition with the relative eigenvalue
    threshold _RANK_TOL (nearly parallel slide equations make it nearly singular: the
    certification then decides).
    """
    N_inv = _inverse(N)
    if N_inv is not None:
        return N_inv, N.shape[0]
    lam, U = np.linalg.eigh(N)
    keep = lam > _RANK_TOL * max(float(lam[-1]), 1e-300)
    Uk = U[:, keep]
    return (Uk / lam[keep]) @ Uk.T, int(keep.sum())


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


def _check_groups(groups, p_W, m):
    """Validate the optional rigid groups (m,) and positions (m,3) [m] of `ImpulseSolver.solve`."""
    if groups is None and p_W is None:
        return None, None
    if groups is None or p_W is None:
        raise ValueError("groups and p_W must be given together (or neither)")
    groups = np.asarray(groups)
    if groups.shape != (m,) or not np.issubdtype(groups.dtype, np.integer) or (groups < 0).any():
        raise ValueError(f"groups must be non-negative ints of shape ({m},)")
    p_W = np.asarray(p_W, dtype=float)
    if p_W.shape != (m, 3) or not np.all(np.isfinite(p_W)):
        raise ValueError(f"p_W must be finite of shape ({m}, 3) [m]")
    return groups.astype(int), p_W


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
        if bias.shape != (m,) or not np.all(np.isfinite(bias)):
            raise ValueError(f"bias must be finite, of shape ({m},) [m/s]")
    return H, J, n_W, v_minus, dfb, bias
