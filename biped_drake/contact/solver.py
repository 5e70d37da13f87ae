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
velocity scale |q_1|_max; only if none does, the interior-point solver Clarabel. The
common steps are compiled (numba kernels, `biped_drake._jit`): the problems are small
(nv = 26, 3 m <= 24 on the walk), so in numpy their cost was the number of calls.

0. Setup (`_setup`): one Cholesky factorization L L^T of H, in reversed velocity order:
   the joints before the base and each limb tip first, so eliminating a joint couples only
   its own limb and the base, which are coupled already; L keeps every zero between limbs
   (its rows' envelopes) and G = L^-1 K_C^T those of the point Jacobians, and the loops
   skip them. Q_1 = G^T G is a Gram matrix, symmetric and PSD by construction; v_+ =
   v_free + L^-T G f (Eq 66). Any H is factored exactly; the order only decides how many
   zeros there are to skip.

1. Stick or separate (`_stick_kernel`): every point of a set S sticks, the others
   separate. Q_1 is singular, so the sticking impulses are a family f* + null(Q_1)
   (internal forces between points): we take (Q_SS + eps D) f_S = -q_S, eps = 1e-11 max
   diag Q_1, D diagonal, plus up to two steps of iterative refinement, which converge to
   the D-weighted minimum-norm member. First S = none (the zero impulse, accepted when
   w = q_1 is in every dual cone), then S = all points and D = I; points that come out
   with f_n <= 0 leave S (they separate) and S is solved again (at most 3 times); if a
   point of S leaves its cone, once more with D_i = 1 / f_n,i (tangential shares
   proportional to the normal loads). Accepted only when |w_S| <= tolerance |q|_max, every
   f_i of S lies in its cone with f_n > 0 and every separating point has w in the dual cone
   (w_n >= μ |w_t| - tolerance |q|_max): then f and w satisfy Eqs 79-84 point by point.

2. Active set on the twist form (`_twist`, `_active_set`, when the points' rigid groups —
   the robot's links — are given). The impulses act on the robot only through each link's
   wrench: with V_g = [omega; v_c] the twist of link g about the mean c_g of its points and
   G (3m, 6 n_g) the points' rows w_i = G_i V - target_i e_n in their local frames
   (`point_twist_rows`), Q_1 = G Λ G^T with Λ the links' Delassus operator (6 n_g square:
   12 for two feet against nv = 26). When the points pin every link (N = G^T G
   invertible: 3 or more non-collinear points per link), P = N^-1 G^T gives Λ = P Q_1 P^T
   and V_free = P (q_1 + target e_n) from step 1's own Q_1, q_1 (no new factorization of
   H). Its first guess "all stick" is the least-squares V of G V = target e_n, W = Λ^-1
   (V - V_free), and the least-norm distribution f = G N^-1 W of that wrench over the
   points: unlike the regularized solve of step 1 it has no null-space pollution (which
   the depth-dependent correction on a slightly tilted sole, not quite a rigid motion,
   otherwise produces), and one reweighting pass fits uneven loads (rule 1: tangential
   shares proportional to the normal loads; rule 2 if a load comes out negative: those
   points carry nothing). It runs whenever step 1 fails (it used to wait for step 1's
   impulses to be "plausible"; without that gate it certifies 1173 instead of 850 of the
   walk's steps). Further guesses (``max_active_set`` > 1) mix modes — stick (w = 0),
   slide along a direction d (Δf = Δf_n (-μ d, 1) on the cone boundary with w_n = μ d .
   w_t), separate — from the violated conditions (`_certify`): a negative normal impulse
   separates the point, a sticking impulse outside its cone slides against it (a whole
   link whose total friction exceeds its total load slides as one), a separated point that
   would penetrate sticks and one that would slide slides along w_t, a sliding point
   follows its slip (secant steps on the slip angle), and a residual of the sticking
   equations slides the point nearest its friction limit. A guess's V is the
   least-squares solution of its equations when they pin the links, else the free
   directions follow the dynamics (penalty `_PENALTY` with `_REFINE` multiplier
   refinements). They run only when the all-stick guess has a whole link sliding
   (`ImpulseSolver._link_slides`, the box's and a foot's slides): on the walk they certify
   28 of those 45 steps and would certify 6 of the 155 others, which step 3 takes.

   Acceptance (`_certify`, `_stick_certified`): point by point, f in the cone
   (||f_t|| <= μ f_n to 1e-9 relative, f_n >= 0), w in the dual cone (w_n - μ ||w_t|| >=
   -tol), complementarity |f . w| <= tol |f|_max and friction against the slip (f_t . w_t
   <= tol |f|_max), tol = ``tolerance`` |q_1|_max: as tight as Clarabel's own solutions at
   its default tolerance (measured on the walk: dual-cone violations <= 1.1e-9,
   complementarity <= 3.9e-9 in these units). Then f is optimal (the problem is convex);
   v_+ follows from f (Eq 66 to rounding).

3. Compiled interior point (`_interior_point`; opt-in, ``interior_point=True``, with the
   active set: when the rigid groups are given and ``active_set``). Off by default: the
   issue asks for the impulse problem to be solved through Drake, so by default every step
   the exact shortcuts above do not certify goes to Clarabel (step 4); this method is as
   accurate as Clarabel (both stop at the same KKT tolerance, neither is exact) and only
   faster: the default 10 s walk took 1.92 / 1.50 s of wall time with it and 2.19 / 1.87 s
   without (two interleaved pairs of `diagram.run_walk` in one process; 974 of its 10240
   contact steps reach this step). A primal-dual method with Nesterov-Todd scaling and
   Mehrotra's predictor-corrector (as CVXOPT's coneqp) on the same scaled problem as
   Clarabel's below, its Newton matrices factored with a pivot floor (1e-13 of their largest
   diagonal entry: near the optimum they are singular to rounding). Its result is not
   trusted: from the fourth iterate on, each iterate's impulses are tested by the acceptance
   above (with w = Q_1 f + q_1 recomputed from f), and the solve stops two iterations after
   the first certified one (each further iterate is more accurate); if none certifies in 50
   iterations (or the iterates break down), Clarabel decides. On the 232 walk steps that the
   all-stick guess misses: 8-17 iterations, 60-100 us (Clarabel: 240-570 us), every one
   certified; against Clarabel at tolerance 1e-10 its v_+ deviates by 6.7e-10 median, 2.4e-6
   at most (relative to the step's velocity scale), Clarabel's at its default 1e-8 by 1.3e-8
   and 3.3e-6 (such steps are nearly degenerate: their v_+ is only fixed to ~sqrt(tolerance)
   by the conditions).

4. Clarabel (interior point, exact second-order cones) on Eqs 69-71 with the Gram matrix
   Q_1 of step 0: the solver handles the singular Q_1 without regularization and returns a
   central (evenly distributed) optimal impulse. The problem is scaled before solving (Q_1
   by its largest diagonal entry, q_1 by its largest entry) so the solver's absolute
   tolerances are relative to the step's own velocity and impulse scales. Programs are
   built once per number of active points (50-150 us each) and only the cost is updated
   per step. Tried and not kept: the velocity (dual) form, n_V variables and the impulses
   as dual variables: no faster here (275 vs 306 us on walk steps) and its impulses, hence
   v_+ from Eq 66, less accurate (v_+ error up to 2e-3 relative at tolerance 1e-8 against
   5.7e-5 for this form).

Measured on the arguments of 3 s of the default walk (3072 contact steps) and 0.5 s of
standing (512), recorded from the plant and solved again by this module and by its previous
(numpy) version in one process, interleaved, median of 5 passes, on a shared 2-core machine:
walking, 54.3 % of the steps by step 1, 39.1 % by step 2 (1173 all-stick, 28 further
guesses), 6.6 % by step 3 when enabled (else by Clarabel) and none by Clarabel (before: 54.3
%, 27.7 %, -, 18.1 %), 26-37 us per contact step instead of 150-190 us (ratio 0.17-0.20);
standing, every step by step 1 (the first, from rest, by the zero impulse), 15-17 us instead
of 56-58 us (ratio 0.29). The two versions' v_+ agree to 3e-15 (relative to the step's
velocity scale) where both used the same step, to 1e-7 where the new one certifies a former
Clarabel step by step 2, and to 3.7e-6 where it does by step 3 (both solutions to tolerance,
see step 3). The compiled steps cost ~30 s of compilation once (cached:
`biped_drake.precompile`).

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
how often each step above solved a run's contact steps (`ImpulsePlant.solver_stats`;
``ImpulseSolver.num_interior_point`` counts step 3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.solvers import ClarabelSolver, MathematicalProgram, SolverOptions

from biped_drake._jit import kernel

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
_PENALTY = 1e6  # penalty weight of unpinned guesses, relative to trace(Λ^-1) / trace(A^T A)
_REFINE = 3  # multiplier refinements of the penalty solution
_RANK_TOL = 1e-10  # relative eigenvalue threshold of the least-squares pseudo-inverse
_IPM_ITERATIONS = 50  # most iterations of the compiled interior-point solve
_IPM_EXTRA = 2  # its iterations after the first certified iterate (accuracy)
_IPM_FLOOR = 1e-13  # its Cholesky pivot floor, relative to the Newton matrix's largest diagonal


@dataclass(frozen=True)
class ImpulseResult:
    """The solution of one impulse problem (Eqs 68-71)."""

    impulse_W: np.ndarray  # (m,3) [N s] contact impulses Δf in W
    impulse_C: np.ndarray  # (m,3) [N s] the same in the local frames (t1, t2, n)
    v_plus: np.ndarray  # (nv,) post-impulse velocity (Eq 66)
    target: np.ndarray  # (m,) [m/s] the normal separation speed bound used
    method: str  # "none" (no points), "stick", "active_set", "interior_point", "clarabel"
    iterations: int  # guesses solved (active set) or interior-point iterations (the others)


_RETRY_STATUSES = ("AlmostSolved", "MaxIterations", "NumericalError", "InsufficientProgress")


class ImpulseSolver:
    """The contact impulse problem (Eqs 68-71) with the exact cone (Eq 69).

    friction μ >= 0, restitution λ in [0, 1]. The certified steps first, Clarabel only when
    they do not certify a solution (module docstring): ``stick_shortcut``, the
    stick/separate guess; ``active_set``, the active-set method on the twist form (for
    points whose rigid groups are given to `solve`), ``max_active_set`` the most guesses the
    active set solves (1: the all-stick guess only); ``interior_point`` (opt-in), the
    compiled interior point after the active set: as accurate as Clarabel and ~4x faster,
    but off by default so that every step the exact shortcuts do not certify is solved by
    Drake (MathematicalProgram + Clarabel), as the issue asks. ``tolerance``: the relative
    KKT tolerance of every certificate and Clarabel's gap/feasibility tolerances (on the
    scaled problem); ``max_iterations``: Clarabel's max_iter. Counters: num_stick,
    num_active_set, num_interior_point, num_clarabel.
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
        interior_point: bool = False,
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
        self.interior_point = bool(interior_point)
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
        self._w_factor = 1.0 / max(3.0, 1.0 + np.sqrt(2.0) * mu)  # see _stick_certified
        self._dim = 3 if mu > 0.0 else 1  # μ = 0: normal impulses only
        self._programs: dict[int, tuple] = {}
        self._workspaces: dict[tuple[int, int], tuple] = {}
        self._twist_workspaces: dict[tuple[int, int], tuple] = {}
        self.num_stick = 0  # number of accepted stick/separate shortcuts so far
        self.num_active_set = 0  # number of problems certified by the active set so far
        self.num_interior_point = 0  # number of certified compiled interior-point solves
        self.num_clarabel = 0  # number of Clarabel solves so far

    def _workspace(self, m: int, nv: int) -> tuple:
        """Return the work arrays of `_fast` for m points and nv velocities (made once)."""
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
        status, up, tol = _fast(
            H, J, n_W, v_minus, dfb, np.zeros(m) if bias is None else bias, self.restitution,
            d, self.tolerance, self._mu_cone, self._mu_dual, self.shortcut, ws, v_plus, f_C,
            f_W,
        )  # fmt: skip
        L, GT, _, v_free, q, Q, target, R_WC, _ = ws
        if up:
            f_W = f_C  # flat ground: the local frames are W
        if status == 1:
            self.num_stick += 1
            return ImpulseResult(f_W, f_C, v_plus, target.copy(), "stick", 0)
        if status < 0:
            raise ValueError("H must be symmetric positive definite (Cholesky failed)")
        f = None
        method = "clarabel"
        iterations = 0
        if self.active_set and d == 3 and groups is not None:
            f, iterations = self._rescue(Q, q, target, groups, p_W, R_WC, up, tol)
            if f is not None:
                method = "active_set"
                self.num_active_set += 1
            elif self.interior_point:
                f, iterations, ok = _interior_point(
                    Q, q, self.friction, tol, self._mu_cone, self._mu_dual, self._w_factor,
                    _IPM_ITERATIONS, _IPM_EXTRA,
                )  # fmt: skip
                if ok:
                    method = "interior_point"
                    self.num_interior_point += 1
                else:
                    f = None
        if f is None:
            f, iterations = self._clarabel(Q, q, m, d)
        _finish(L, GT, v_free, f, R_WC, up, d, v_plus, f_C, f_W)  # Eq 66
        return ImpulseResult(f_W, f_C, v_plus, target.copy(), method, iterations)

    def _rescue(self, Q, q, target, groups, p_W, R_WC, up, tol):
        """Return (f (3m,), guesses) from the active set on the twist form, or (None, n).

        Twists V_g = [omega; v_c] of each group about the mean c_g of its points: G holds
        the points' rows (`point_twist_rows`). When the points pin every group (N = G^T G
        invertible), the twist form follows from Q_1 and q_1 alone: with P = N^-1 G^T,
        Λ = P Q_1 P^T (as Q_1 = G Λ G^T) and V_free = P (q_1 + target e_n) (module
        docstring); otherwise (None, 0): the interior point decides.
        """
        labels, n_g = _labels(groups)
        m = labels.shape[0]
        key = (m, n_g)
        tw = self._twist_workspaces.get(key)
        if tw is None:  # G, Λ, V_free, f, w
            nw = 6 * n_g
            tw = self._twist_workspaces[key] = (
                np.zeros((3 * m, nw)), np.zeros((nw, nw)), np.zeros(nw), np.zeros((m, 3)),
                np.zeros((m, 3)),
            )  # fmt: skip
        G, Lam, V_free, f, w = tw
        status = _twist(
            Q, q, target, labels, p_W, R_WC, up, tol, self._mu_cone, self._mu_dual,
            self._w_factor, G, Lam, V_free, f, w,
        )  # fmt: skip
        if status == 0:
            return None, 0
        if status == 1:
            return f.ravel(), 1
        if self.max_active_set == 1 or not self._link_slides(f, labels, n_g):
            return None, 1
        f, k, ok = _active_set(
            G, Lam, V_free, target, q, tol, labels, n_g, f, w, self.friction, self._mu_cone,
            self._mu_dual, self.max_active_set,
        )  # fmt: skip
        return (f.ravel() if ok else None), k

    # ------------------------------------------------------------------ active set
    def _link_slides(self, f, labels, n_g) -> bool:
        """Return True if the all-stick f (m,3) leaves a cone and a link slides as a whole.

        The first rule of `_certify`: a link whose points need more friction in total than
        their total load allows (|sum f_t| > μ sum f_n) slides; the further guesses of the
        active set start there. Measured on the walk, they certify 62 % of such steps and
        4 % of the others, which the interior-point solve takes directly.
        """
        fn = f[:, 2]
        if not ((fn < 0.0).any() or (np.hypot(f[:, 0], f[:, 1]) > self._mu_cone * fn).any()):
            return False
        F = [np.bincount(labels, f[:, j], minlength=n_g) for j in range(3)]
        return bool((np.hypot(F[0], F[1]) > self._mu_cone * F[2]).any())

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

    def _clarabel(self, Q, q, m, d):
        """Return (f (d m,), iterations) from Clarabel on the scaled problem, or raise.

        Q = Q_1 = G^T G (G = L^-1 K_C, L the Cholesky factor of H): exactly PSD for it.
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
        if not result.is_success():
            raise RuntimeError(
                f"contact impulse problem ({m} points) not solved: Clarabel status {status} "
                f"({result.get_solution_result().name}) after {iterations} iterations"
            )
        return result.GetSolution(z) * (sq / sQ), iterations


# ---------------------------------------------------------------------- numba kernels
# Plain loops over float64 arrays (biped_drake._jit): the problems are small (nv ~ 26,
# 3 m <= 48), so their cost in numpy is the number of calls, not the flops.


@kernel
def _mm(A, B):
    """Return A B (no BLAS: numba's matmul needs SciPy)."""
    n, p = A.shape
    k = B.shape[1]
    C = np.zeros((n, k))
    for i in range(n):
        for j in range(p):
            a = A[i, j]
            if a != 0.0:
                for c in range(k):
                    C[i, c] += a * B[j, c]
    return C


@kernel
def _mv(A, x):
    """Return A x."""
    n, p = A.shape
    y = np.zeros(n)
    for i in range(n):
        s = 0.0
        for j in range(p):
            s += A[i, j] * x[j]
        y[i] = s
    return y


@kernel
def _mtv(A, x):
    """Return A^T x."""
    n, p = A.shape
    y = np.zeros(p)
    for i in range(n):
        a = x[i]
        if a != 0.0:
            for j in range(p):
                y[j] += A[i, j] * a
    return y


@kernel
def _chol(A):
    """Return (L, ok): the lower Cholesky factor of the symmetric A (ok False: not PD)."""
    n = A.shape[0]
    L = np.zeros((n, n))
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            return L, False
        p = math.sqrt(s)
        L[j, j] = p
        for i in range(j + 1, n):
            t = A[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / p
    return L, True


@kernel
def _chol_solve(L, b):
    """Return x with L L^T x = b (L lower triangular)."""
    n = b.shape[0]
    x = b.copy()
    for i in range(n):  # L y = b
        s = x[i]
        for k in range(i):
            s -= L[i, k] * x[k]
        x[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):  # L^T x = y
        s = x[i]
        for k in range(i + 1, n):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]
    return x


@kernel
def _back(L, b):
    """Return x with L^T x = b (L lower triangular)."""
    n = b.shape[0]
    x = b.copy()
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]
    return x


@kernel
def _spd_inverse(N):
    """Return (N^-1, ok) of a symmetric N by Cholesky; ok also needs N N^-1 = I to 1e-9."""
    n = N.shape[0]
    L, ok = _chol(N)
    Ni = np.zeros((n, n))
    if not ok:
        return Ni, False
    e = np.zeros(n)
    for j in range(n):
        e[:] = 0.0
        e[j] = 1.0
        Ni[:, j] = _chol_solve(L, e)
    for i in range(n):  # N numerically invertible: N N^-1 = I to 1e-9
        for j in range(n):
            s = -1.0 if i == j else 0.0
            for k in range(n):
                s += N[i, k] * Ni[k, j]
            if not abs(s) < 1e-9:
                return Ni, False
    return Ni, True


@kernel
def _frames(n_W):
    """Return R_WC (m,3,3): `contact_frames` as a loop."""
    m = n_W.shape[0]
    R = np.empty((m, 3, 3))
    for i in range(m):
        n0, n1, n2 = n_W[i, 0], n_W[i, 1], n_W[i, 2]
        if abs(n0) > 0.9:
            e0, e1 = 0.0, 1.0
        else:
            e0, e1 = 1.0, 0.0
        en = e0 * n0 + e1 * n1
        t0, t1, t2 = e0 - en * n0, e1 - en * n1, -en * n2
        s = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
        t0, t1, t2 = t0 / s, t1 / s, t2 / s
        R[i, 0, 0], R[i, 1, 0], R[i, 2, 0] = t0, t1, t2
        R[i, 0, 1] = n1 * t2 - n2 * t1  # t2 = n x t1
        R[i, 1, 1] = n2 * t0 - n0 * t2
        R[i, 2, 1] = n0 * t1 - n1 * t0
        R[i, 0, 2], R[i, 1, 2], R[i, 2, 2] = n0, n1, n2
    return R


@kernel
def _envelope_cholesky(Hr, L, first):
    """Factor Hr = L L^T (L lower) in place; return False if Hr is not positive definite.

    first[i] is set to the first nonzero column of row i of Hr (its envelope): the factor
    has no entry left of it (fill-in stays inside the envelope), so the loops start there.
    """
    n = Hr.shape[0]
    for i in range(n):
        k = 0
        while k < i and Hr[i, k] == 0.0:
            k += 1
        first[i] = k
        for j in range(k):
            L[i, j] = 0.0
    for i in range(n):
        fi = first[i]
        for j in range(fi, i):
            s = Hr[i, j]
            for k in range(max(fi, first[j]), j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
        s = Hr[i, i]
        for k in range(fi, i):
            s -= L[i, k] * L[i, k]
        if not s > 0.0:
            return False
        L[i, i] = math.sqrt(s)
        for j in range(i + 1, n):
            L[i, j] = 0.0
    return True


@kernel
def _setup(H, J, R, up, v, dfb, bias, restitution, d, L, GT, first, v_free, q, Q, target):
    """Fill the problem data of Eqs 66-71 in the local frames; return False if H is not PD.

    rows = K_C^T (d m, nv) (d = 3: rows t1, t2, n of each point; d = 1: n only), target =
    max(λ |v_n-|, bias) of approaching points (`normal_target`), v_free = v + H^-1 dfb,
    q = rows v_free - target e_n (Eq 71) and Q = G^T G = K_C^T H^-1 K_C (Eq 70), with L the
    Cholesky factor of H in reversed velocity order and GT = (L^-1 rows^T)^T in that order
    (first: the envelope of L's rows). Reversed, the joints come before the base and each
    limb's joints tip first: eliminating a joint then couples only its own limb's joints
    and the base, which are coupled already, so L keeps every zero of H left of each row's
    first nonzero (its envelope: all zeros between different limbs) and each row of GT
    those of its point's Jacobian (zero up to its limb's first joint); the loops skip them.
    Any H is factored exactly; the order only decides how many zeros there are to skip.
    """
    nv = H.shape[0]
    m = J.shape[0]
    r = d * m
    Hr = np.empty((nv, nv))
    for a in range(nv):
        for b in range(nv):
            Hr[a, b] = H[nv - 1 - a, nv - 1 - b]
    if not _envelope_cholesky(Hr, L, first):
        return False
    for i in range(m):  # GT <- rows = K_C^T (Eq 65 in the local axes), reversed order
        for a in range(d):
            c = a if d == 3 else 2
            row = GT[d * i + a]
            for k in range(nv):
                if up:
                    row[nv - 1 - k] = J[i, c, k]
                else:
                    row[nv - 1 - k] = (
                        R[i, 0, c] * J[i, 0, k] + R[i, 1, c] * J[i, 1, k] + R[i, 2, c] * J[i, 2, k]
                    )
    start = np.empty(r, dtype=np.int64)  # first nonzero of each row of GT
    for c in range(r):
        k = 0
        while k < nv and GT[c, k] == 0.0:
            k += 1
        start[c] = k
    for i in range(m):
        target[i] = bias[i]
    if restitution > 0.0:  # Eq 83 with the position correction (normal_target)
        for i in range(m):
            c = d * i + d - 1
            vn = 0.0
            for k in range(start[c], nv):
                vn += GT[c, k] * v[nv - 1 - k]
            if vn < 0.0:
                target[i] = max(-restitution * vn, bias[i])
    y = np.empty(nv)  # v_free = v + H^-1 dfb
    for k in range(nv):
        y[k] = dfb[nv - 1 - k]
    y = _chol_solve(L, y)
    for k in range(nv):
        v_free[nv - 1 - k] = v[nv - 1 - k] + y[k]
    for c in range(r):  # Eq 71 with the normal target
        s = 0.0
        for k in range(start[c], nv):
            s += GT[c, k] * v_free[nv - 1 - k]
        q[c] = s
    for i in range(m):
        q[d * i + d - 1] -= target[i]
    c = 0  # G = L^-1 rows^T: forward substitution of the rows of GT, four at a time
    while c + 4 <= r:  # (four independent sums per k: the same sums, less latency)
        lo = min(min(start[c], start[c + 1]), min(start[c + 2], start[c + 3]))
        x0, x1, x2, x3 = GT[c], GT[c + 1], GT[c + 2], GT[c + 3]
        for i in range(lo, nv):
            s0, s1, s2, s3 = x0[i], x1[i], x2[i], x3[i]
            for k in range(max(first[i], lo), i):
                a = L[i, k]
                s0 -= a * x0[k]
                s1 -= a * x1[k]
                s2 -= a * x2[k]
                s3 -= a * x3[k]
            p = L[i, i]
            x0[i], x1[i], x2[i], x3[i] = s0 / p, s1 / p, s2 / p, s3 / p
        c += 4
    while c < r:
        x = GT[c]
        for i in range(start[c], nv):
            s = x[i]
            for k in range(max(first[i], start[c]), i):
                s -= L[i, k] * x[k]
            x[i] = s / L[i, i]
        c += 1
    for a in range(r):  # Eq 70: Q = G^T G (symmetric by construction), four columns at a time
        xa = GT[a]
        b = a
        while b + 4 <= r:
            lo = max(start[a], min(min(start[b], start[b + 1]), min(start[b + 2], start[b + 3])))
            y0, y1, y2, y3 = GT[b], GT[b + 1], GT[b + 2], GT[b + 3]
            s0 = s1 = s2 = s3 = 0.0
            for k in range(lo, nv):
                x = xa[k]
                s0 += x * y0[k]
                s1 += x * y1[k]
                s2 += x * y2[k]
                s3 += x * y3[k]
            Q[a, b], Q[a, b + 1], Q[a, b + 2], Q[a, b + 3] = s0, s1, s2, s3
            Q[b, a], Q[b + 1, a], Q[b + 2, a], Q[b + 3, a] = s0, s1, s2, s3
            b += 4
        while b < r:
            s = 0.0
            yb = GT[b]
            for k in range(max(start[a], start[b]), nv):
                s += xa[k] * yb[k]
            Q[a, b] = s
            Q[b, a] = s
            b += 1
    return True


@kernel
def _finish(L, GT, v_free, f, R, up, d, v_plus, f_C, f_W):
    """Fill v_plus = v_free + H^-1 K_C f (Eq 66), f_C (m,3) and f_W (m,3) of the impulses f.

    L, GT: the reversed-order factors of `_setup` (H^-1 K_C f = L^-T G f, reversed); on
    flat ground (up) f_W is left alone (W is the local frame: the caller uses f_C).
    """
    r, nv = GT.shape
    m = r // d
    g = np.zeros(nv)
    for c in range(r):
        fc = f[c]
        if fc != 0.0:
            row = GT[c]
            for k in range(nv):
                g[k] += row[k] * fc
    g = _back(L, g)
    for k in range(nv):
        v_plus[nv - 1 - k] = v_free[nv - 1 - k] + g[k]
    f_C[:] = 0.0
    for i in range(m):
        for a in range(d):
            f_C[i, a if d == 3 else 2] = f[d * i + a]
    if not up:
        for i in range(m):
            for a in range(3):
                f_W[i, a] = R[i, a, 0] * f_C[i, 0] + R[i, a, 1] * f_C[i, 1] + R[i, a, 2] * f_C[i, 2]


@kernel
def _fast(
    H, J, n_W, v, dfb, bias, restitution, d, tolerance, mu_cone, mu_dual, shortcut, ws, v_plus,
    f_C, f_W,
):  # fmt: skip
    """Set up the problem (`_setup`) in the workspace ws and try the stick/separate shortcut.

    ws = (L, GT, first, v_free, q, Q, target, R_WC, f) for this (m, nv). Returns (status,
    up, tol): status -1: H not positive definite; 1: the shortcut certified f, and v_plus
    (nv,), f_C, f_W (m,3) hold its solution (`_finish`); 0: it did not or was not asked
    (shortcut False). up: every normal is +z (flat ground: local frames = W); tol =
    tolerance |q_1|_max.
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
    q_max = 0.0
    for a in range(q.shape[0]):
        q_max = max(q_max, abs(q[a]))
    tol = tolerance * q_max
    if shortcut:
        f_S, ok = _stick_kernel(Q, q, d, tol, mu_cone, mu_dual)
        f[:] = f_S
        if ok:
            _finish(L, GT, v_free, f, R, up, d, v_plus, f_C, f_W)
            return 1, up, tol
    return 0, up, tol


@kernel
def _weighted_solve(Q, q, e, tol):
    """Return (f, ok): (Q + diag e) f = -q with two refinement steps, ok iff |Q f + q| <= tol."""
    n = q.shape[0]
    Qe = Q.copy()
    for i in range(n):
        Qe[i, i] += e[i]
    L, ok = _chol(Qe)
    f = np.zeros(n)
    if not ok:
        return f, False
    f = -_chol_solve(L, q)
    for k in range(3):
        w = q.copy()
        worst = 0.0
        for i in range(n):
            s = w[i]
            for j in range(n):
                s += Q[i, j] * f[j]
            w[i] = s
            worst = max(worst, abs(s))
        if worst <= tol:
            return f, True
        if k < 2:
            f -= _chol_solve(L, w)
    return f, False


@kernel
def _stick_kernel(Q, q, d, tol, mu_cone, mu_dual):
    """Return (f (d m,), ok): the stick/separate shortcut (module docstring, step 1)."""
    r = q.shape[0]
    m = r // d
    diag_max = 0.0
    for i in range(r):
        diag_max = max(diag_max, Q[i, i])
    eps = 1e-11 * diag_max
    f = np.zeros(r)
    separate = True  # every point separates: the zero impulse, if w = q_1 is in every dual cone
    for i in range(m):
        slack = q[d * i + d - 1]
        if d == 3:
            slack -= mu_dual * math.sqrt(q[3 * i] ** 2 + q[3 * i + 1] ** 2)
        separate = separate and slack >= -tol
    if separate:
        return f, True
    in_s = np.ones(m, dtype=np.bool_)
    for _ in range(4):
        pts = np.flatnonzero(in_s)
        k = pts.size
        cols = np.empty(d * k, dtype=np.int64)
        for j in range(k):
            for a in range(d):
                cols[d * j + a] = d * pts[j] + a
        n = d * k
        Q_S = np.empty((n, n))
        q_S = np.empty(n)
        for a in range(n):
            q_S[a] = q[cols[a]]
            for b in range(n):
                Q_S[a, b] = Q[cols[a], cols[b]]
        f_S, ok = _weighted_solve(Q_S, q_S, np.full(n, eps), tol)
        if not ok:
            return f, False
        # points with f_n <= 0 separate: solve again without them
        positive = True
        for j in range(k):
            if not f_S[d * j + d - 1] > 0.0:
                positive = False
                in_s[pts[j]] = False
        if not positive:
            if not in_s.any():
                return f, False
            continue
        if d == 3 and not _in_cones(f_S, mu_cone):
            # tangential shares proportional to the normal loads: D_i = 1 / f_n,i
            fn_max = 0.0
            for j in range(k):
                fn_max = max(fn_max, f_S[3 * j + 2])
            e = np.empty(n)
            for j in range(k):
                w = eps * (fn_max / f_S[3 * j + 2])
                e[3 * j] = w
                e[3 * j + 1] = w
                e[3 * j + 2] = w
            f_S, ok = _weighted_solve(Q_S, q_S, e, tol)
            if not ok:
                return f, False
            for j in range(k):
                if not f_S[3 * j + 2] > 0.0:
                    return f, False
            if not _in_cones(f_S, mu_cone):
                return f, False  # friction saturated or loads spread badly
        for a in range(n):
            f[cols[a]] = f_S[a]
        if k == m:
            return f, True
        # separating points: w = Q f + q in the dual cone (Eqs 83, 84)
        for i in range(m):
            if in_s[i]:
                continue
            w = np.zeros(d)
            for a in range(d):
                s = q[d * i + a]
                for c in range(n):
                    s += Q[d * i + a, cols[c]] * f_S[c]
                w[a] = s
            slack = w[d - 1]
            if d == 3:
                slack -= mu_dual * math.sqrt(w[0] * w[0] + w[1] * w[1])
            if not slack >= -tol:
                return f, False
        return f, True
    return f, False


@kernel
def _in_cones(f, mu_cone):
    """Return True if every f_i = (f_t1, f_t2, f_n) has ||f_t||^2 <= (mu_cone f_n)^2 (Eq 69)."""
    mu2 = mu_cone * mu_cone
    for i in range(f.shape[0] // 3):
        a, b, c = f[3 * i], f[3 * i + 1], f[3 * i + 2]
        if a * a + b * b - mu2 * c * c > 0.0:
            return False
    return True


@kernel
def _stick_certified(f, w, tol, mu_cone, mu_dual, w_factor):
    """Return True if all-stick impulses f (m,3), velocities w (m,3) meet Eqs 79-84 (lean)."""
    m = f.shape[0]
    fmax = 0.0
    wmax = 0.0
    mu2 = mu_cone * mu_cone
    for i in range(m):
        for a in range(3):
            if not (math.isfinite(f[i, a]) and math.isfinite(w[i, a])):
                return False
        if not f[i, 2] >= 0.0:
            return False
        if f[i, 0] * f[i, 0] + f[i, 1] * f[i, 1] - mu2 * f[i, 2] * f[i, 2] > 0.0:
            return False
        for a in range(3):
            fmax = max(fmax, abs(f[i, a]))
            wmax = max(wmax, abs(w[i, a]))
    if wmax <= tol * w_factor:
        return True
    tol_f = tol * fmax  # the conditions themselves (Eqs 80, 83, 84)
    for i in range(m):
        if w[i, 2] - mu_dual * math.sqrt(w[i, 0] ** 2 + w[i, 1] ** 2) < -tol:
            return False
        if abs(f[i, 0] * w[i, 0] + f[i, 1] * w[i, 1] + f[i, 2] * w[i, 2]) > tol_f:
            return False
        if f[i, 0] * w[i, 0] + f[i, 1] * w[i, 1] > tol_f:
            return False
    return True


@kernel
def _twist_velocities(G, Lam, q, y, n_g):
    """Return w = q + G Λ G^T y (m,3): the points' velocities of impulses y (twist form)."""
    r = q.shape[0]
    nw = 6 * n_g
    W = np.zeros(nw)
    for c in range(r):
        if y[c] != 0.0:
            for j in range(nw):
                W[j] += G[c, j] * y[c]
    V = _mv(Lam, W)
    w = q.copy()
    for c in range(r):
        s = 0.0
        for j in range(nw):
            s += G[c, j] * V[j]
        w[c] += s
    return w.reshape(r // 3, 3)


@kernel
def _twist(Q, q, target, labels, p_W, R, up, tol, mu_cone, mu_dual, w_factor, G, Lam, V_free, f, w):
    """Return the status of the twist form's all-stick guess (module docstring, step 2).

    Fills G (3m, 6 n_g), Λ, V_free (6 n_g,) and the guess's f, w (m,3) (after the
    reweighting pass, if any). Status 0: the points do not pin every group (N not
    invertible) or Λ is not positive definite; 1: certified (`_stick_certified`); 2: not
    certified.
    """
    m = labels.shape[0]
    r = 3 * m
    nw = G.shape[1]
    n_g = nw // 6
    G[:] = 0.0
    N_inv = np.zeros((nw, nw))
    c = np.zeros((n_g, 3))  # each group's reference point: the mean of its points
    counts = np.zeros(n_g)
    for i in range(m):
        c[labels[i]] += p_W[i]
        counts[labels[i]] += 1.0
    for g in range(n_g):
        c[g] /= max(counts[g], 1.0)
    for i in range(m):  # point_twist_rows: v_p = v_c + omega x r = [-[r x] | I] V (Eq 65)
        rx, ry, rz = (
            p_W[i, 0] - c[labels[i], 0],
            p_W[i, 1] - c[labels[i], 1],
            p_W[i, 2] - c[labels[i], 2],
        )
        E = np.zeros((3, 6))
        E[0, 1], E[0, 2] = rz, -ry
        E[1, 0], E[1, 2] = -rz, rx
        E[2, 0], E[2, 1] = ry, -rx
        E[0, 3] = E[1, 4] = E[2, 5] = 1.0
        o = 6 * labels[i]
        for a in range(3):
            for j in range(6):
                if up:
                    G[3 * i + a, o + j] = E[a, j]
                else:
                    G[3 * i + a, o + j] = (
                        R[i, 0, a] * E[0, j] + R[i, 1, a] * E[1, j] + R[i, 2, a] * E[2, j]
                    )
    for g in range(n_g):  # N = G^T G is block diagonal: invert each group's 6x6 block
        o = 6 * g
        N = np.zeros((6, 6))
        for i in range(m):
            if labels[i] == g:
                for a in range(3):
                    for j in range(6):
                        for k in range(6):
                            N[j, k] += G[3 * i + a, o + j] * G[3 * i + a, o + k]
        Ni, ok = _spd_inverse(N)
        if not ok:
            return 0
        N_inv[o : o + 6, o : o + 6] = Ni
    P = _mm(N_inv, G.T.copy())  # (nw, r)
    PQP = _mm(_mm(P, Q), P.T.copy())  # Λ = P Q_1 P^T (Q_1 = G Λ G^T)
    for a in range(nw):
        for b in range(nw):
            Lam[a, b] = 0.5 * (PQP[a, b] + PQP[b, a])
    c_stick = np.zeros(r)
    for i in range(m):
        c_stick[3 * i + 2] = target[i]
    V_free[:] = _mv(P, q + c_stick)
    L, ok = _chol(Lam)
    if not ok:
        return 0
    # all stick: least-squares V of G V = c, W = Λ^-1 (V - V_free), f = G N^-1 W
    V = _mv(N_inv, _mtv(G, c_stick))
    W = _chol_solve(L, V - V_free)
    y = _mv(G, _mv(N_inv, W))
    f[:] = y.reshape(m, 3)
    w[:] = _twist_velocities(G, Lam, q, y, n_g)
    if _stick_certified(f, w, tol, mu_cone, mu_dual, w_factor):
        return 1
    # uneven loads: the same W redistributed (rule 2 if a load is negative, else rule 1):
    # D_i = (load_i, load_i, 1), and D_i = 0 where f_n <= 0 (rule 2); f = D G N_w^-1 W
    fn_abs = 0.0
    fn_min = np.inf
    for i in range(m):
        fn_abs = max(fn_abs, abs(f[i, 2]))
        fn_min = min(fn_min, f[i, 2])
    rule2 = fn_min < 0.0
    D = np.ones(r)
    for i in range(m):
        load = max(f[i, 2], 0.0) / max(fn_abs, 1e-300)
        D[3 * i] = load
        D[3 * i + 1] = load
        if rule2 and f[i, 2] <= 0.0:
            D[3 * i] = D[3 * i + 1] = D[3 * i + 2] = 0.0
    Nw_inv = np.zeros((nw, nw))
    for g in range(n_g):
        o = 6 * g
        N = np.zeros((6, 6))
        for i in range(m):
            if labels[i] == g:
                for a in range(3):
                    for j in range(6):
                        for k in range(6):
                            N[j, k] += G[3 * i + a, o + j] * D[3 * i + a] * G[3 * i + a, o + k]
        Ni, ok = _spd_inverse(N)
        if not ok:  # the remaining points cannot carry the wrench: keep the first guess
            return 2
        Nw_inv[o : o + 6, o : o + 6] = Ni
    y = D * _mv(G, _mv(Nw_inv, W))
    f[:] = y.reshape(m, 3)
    w[:] = _twist_velocities(G, Lam, q, y, n_g)
    if _stick_certified(f, w, tol, mu_cone, mu_dual, w_factor):
        return 1
    return 2


@kernel
def _labels(groups):
    """Return (labels (m,), n_g): the groups numbered 0 .. n_g - 1 in order of appearance."""
    m = groups.shape[0]
    labels = np.empty(m, dtype=np.int64)
    seen = np.empty(m, dtype=groups.dtype)
    n_g = 0
    for i in range(m):
        label = -1
        for g in range(n_g):
            if seen[g] == groups[i]:
                label = g
                break
        if label < 0:
            seen[n_g] = groups[i]
            label = n_g
            n_g += 1
        labels[i] = label
    return labels, n_g


@kernel
def _chol_floor(A, floor):
    """Return the lower Cholesky factor of the symmetric A, pivots floored at floor max diag A.

    The floor is a dynamic regularization (as in interior-point solvers' factorizations):
    near the optimum the Newton matrices of `_interior_point` are singular to rounding.
    """
    n = A.shape[0]
    delta = 0.0
    for j in range(n):
        delta = max(delta, A[j, j])
    delta = max(floor * delta, 1e-300)
    L = np.zeros((n, n))
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        p = math.sqrt(s if s > delta else delta)
        L[j, j] = p
        for i in range(j + 1, n):
            t = A[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / p
    return L


@kernel
def _soc_step(u, du):
    """Return the largest step a > 0 with u + a du in the second-order cone (inf: none)."""
    n1 = math.sqrt(u[1] * u[1] + u[2] * u[2])
    c0 = (u[0] - n1) * (u[0] + n1)
    a = du[0] * du[0] - du[1] * du[1] - du[2] * du[2]
    b = 2.0 * (u[0] * du[0] - u[1] * du[1] - u[2] * du[2])
    best = np.inf
    if a == 0.0:
        if b < 0.0:
            best = -c0 / b
    else:
        disc = b * b - 4.0 * a * c0
        if disc >= 0.0:
            s = math.sqrt(disc)
            h = -0.5 * (b + (s if b >= 0.0 else -s))
            if h != 0.0:
                for root in (h / a, c0 / h):
                    if root > 0.0 and root < best:
                        best = root
    if du[0] < 0.0 and -u[0] / du[0] < best:
        best = -u[0] / du[0]
    return best


@kernel
def _interior_point(Q, q, mu, tol, mu_cone, mu_dual, w_factor, max_iter, extra):
    """Return (f (3m,), iterations, ok): a certified solution of Eqs 69-71, or ok False.

    Primal-dual interior point (Nesterov-Todd scaling, Mehrotra predictor-corrector, as in
    CVXOPT's coneqp) on the scaled problem min 1/2 x^T P x + c^T x, x in the standard
    second-order cones, x_i = (μ f_n, f_t1, f_t2): P = M^T Q_1 M / max diag Q_1, c =
    M^T q_1 / max |q_1|. The dual variable z = P x + c is the points' velocity w in the dual
    cone. From the fourth iterate on, each iterate's impulses are tested by
    `_stick_certified` (exact cone, w = Q_1 f + q_1 from f, tolerance tol); the solve stops
    ``extra`` iterations after the first certified one (each further iterate is more
    accurate) and returns the last certified one, or ok False after max_iter iterations or
    a numerical breakdown (then Clarabel decides).
    """
    n = q.shape[0]
    m = n // 3
    f = np.zeros(n)
    sQ = 0.0
    sq = 0.0
    for a in range(n):
        sQ = max(sQ, Q[a, a])
        sq = max(sq, abs(q[a]))
    if sQ == 0.0 or sq == 0.0:  # no load at all: zero impulse is optimal
        return f, 0, True
    perm = np.empty(n, dtype=np.int64)  # x index -> f index
    sc = np.empty(n)  # f = sc * x (in f's index)
    for i in range(m):
        perm[3 * i], perm[3 * i + 1], perm[3 * i + 2] = 3 * i + 2, 3 * i, 3 * i + 1
        sc[3 * i], sc[3 * i + 1], sc[3 * i + 2] = 1.0 / mu, 1.0, 1.0
    P = np.empty((n, n))
    c = np.empty(n)
    for a in range(n):
        c[a] = q[perm[a]] * sc[a] / sq
        for b in range(n):
            P[a, b] = Q[perm[a], perm[b]] * (sc[a] * sc[b] / sQ)
    # start (CVXOPT): (P + I) x = -c, z = -x, both shifted into the cones
    K = P.copy()
    for a in range(n):
        K[a, a] += 1.0
    x = -_chol_solve(_chol_floor(K, _IPM_FLOOR), c)
    z = -x
    for v in (x, z):
        t = -np.inf
        for i in range(m):
            t = max(t, math.sqrt(v[3 * i + 1] ** 2 + v[3 * i + 2] ** 2) - v[3 * i])
        if t >= -1e-8:
            for i in range(m):
                v[3 * i] += 1.0 + t
    W = np.empty((m, 3, 3))
    Wi = np.empty((m, 3, 3))
    Wi2 = np.empty((m, 3, 3))
    lam = np.empty(n)
    r = np.empty(n)
    fx = np.empty(n)
    found = -1
    last = max_iter
    for it in range(max_iter):
        gap = 0.0
        for a in range(n):
            s = c[a] - z[a]
            for b in range(n):
                s += P[a, b] * x[b]
            r[a] = s  # dual residual P x + c - z
            gap += x[a] * z[a]
        if not math.isfinite(gap):
            break
        if it >= 3:
            for a in range(n):
                fx[perm[a]] = x[a] * sc[a] * (sq / sQ)
            w = q.copy()
            for a in range(n):
                s = 0.0
                for b in range(n):
                    s += Q[a, b] * fx[b]
                w[a] += s
            if _stick_certified(fx.reshape(m, 3), w.reshape(m, 3), tol, mu_cone, mu_dual, w_factor):
                f[:] = fx
                last = it
                if found < 0:
                    found = it
                if it >= found + extra:
                    return f, it, True
        # Nesterov-Todd scaling of each cone: W z = W^-1 x = lam (CVXOPT's formulas)
        ok = True
        for i in range(m):
            o = 3 * i
            nx = math.sqrt(x[o + 1] ** 2 + x[o + 2] ** 2)
            nz = math.sqrt(z[o + 1] ** 2 + z[o + 2] ** 2)
            ax = (x[o] - nx) * (x[o] + nx)
            az = (z[o] - nz) * (z[o] + nz)
            if not (ax > 0.0 and az > 0.0 and x[o] > 0.0 and z[o] > 0.0):
                ok = False
                break
            ax = math.sqrt(ax)
            az = math.sqrt(az)
            xb0, xb1, xb2 = x[o] / ax, x[o + 1] / ax, x[o + 2] / ax
            zb0, zb1, zb2 = z[o] / az, z[o + 1] / az, z[o + 2] / az
            g = math.sqrt(0.5 * (1.0 + xb0 * zb0 + xb1 * zb1 + xb2 * zb2))
            w0 = (xb0 + zb0) / (2.0 * g)  # the scaling point: (x̄ + J z̄) / (2 γ)
            w1 = (xb1 - zb1) / (2.0 * g)
            w2 = (xb2 - zb2) / (2.0 * g)
            beta = math.sqrt(ax / az)
            t = math.sqrt(2.0 * (w0 + 1.0))
            v0, v1, v2 = (w0 + 1.0) / t, w1 / t, w2 / t  # W = beta (2 v v^T - J)
            vv = (v0, v1, v2)
            for a in range(3):
                for b in range(3):
                    jab = 0.0 if a != b else (1.0 if a == 0 else -1.0)
                    sa = 1.0 if a == 0 else -1.0
                    sb = 1.0 if b == 0 else -1.0
                    W[i, a, b] = beta * (2.0 * vv[a] * vv[b] - jab)
                    Wi[i, a, b] = (2.0 * sa * vv[a] * sb * vv[b] - jab) / beta  # J W J / b^2
            for a in range(3):
                s = 0.0
                for b in range(3):
                    s += W[i, a, b] * z[o + b]
                lam[o + a] = s
                for b in range(3):
                    Wi2[i, a, b] = (
                        Wi[i, a, 0] * Wi[i, 0, b]
                        + Wi[i, a, 1] * Wi[i, 1, b]
                        + Wi[i, a, 2] * Wi[i, 2, b]
                    )
        if not ok:
            break
        # Newton matrix P + W^-2 (eliminating dz = W^-1 u - W^-2 dx)
        K = P.copy()
        for i in range(m):
            o = 3 * i
            for a in range(3):
                for b in range(3):
                    K[o + a, o + b] += Wi2[i, a, b]
        L = _chol_floor(K, _IPM_FLOOR)
        mu_c = gap / m
        sigma = 0.0
        dxa = np.empty(n)
        dza = np.empty(n)
        alpha = 0.0
        for phase in range(2):
            u = np.empty(n)  # lam \ rc (Jordan division) of the complementarity target
            for i in range(m):
                o = 3 * i
                l0, l1, l2 = lam[o], lam[o + 1], lam[o + 2]
                if phase == 0:  # affine: rc = -lam o lam, u = -lam
                    u[o], u[o + 1], u[o + 2] = -l0, -l1, -l2
                    continue
                ds = np.zeros(3)  # W^-1 dx_a, W dz_a
                dt = np.zeros(3)
                for a in range(3):
                    for b in range(3):
                        ds[a] += Wi[i, a, b] * dxa[o + b]
                        dt[a] += W[i, a, b] * dza[o + b]
                r0 = -(l0 * l0 + l1 * l1 + l2 * l2) - (
                    ds[0] * dt[0] + ds[1] * dt[1] + ds[2] * dt[2]
                )
                r0 += sigma * mu_c
                r1 = -2.0 * l0 * l1 - (ds[0] * dt[1] + dt[0] * ds[1])
                r2 = -2.0 * l0 * l2 - (ds[0] * dt[2] + dt[0] * ds[2])
                det = (l0 - math.sqrt(l1 * l1 + l2 * l2)) * (l0 + math.sqrt(l1 * l1 + l2 * l2))
                y0 = (l0 * r0 - l1 * r1 - l2 * r2) / det
                u[o], u[o + 1], u[o + 2] = y0, (r1 - y0 * l1) / l0, (r2 - y0 * l2) / l0
            Wiu = np.empty(n)
            for i in range(m):
                o = 3 * i
                for a in range(3):
                    Wiu[o + a] = (
                        Wi[i, a, 0] * u[o] + Wi[i, a, 1] * u[o + 1] + Wi[i, a, 2] * u[o + 2]
                    )
            rhs = Wiu - r
            dx = _chol_solve(L, rhs)
            res = rhs.copy()  # one step of iterative refinement against the unfloored K
            for a in range(n):
                s = 0.0
                for b in range(n):
                    s += K[a, b] * dx[b]
                res[a] -= s
            dx += _chol_solve(L, res)
            dz = Wiu.copy()
            for i in range(m):
                o = 3 * i
                for a in range(3):
                    dz[o + a] -= (
                        Wi2[i, a, 0] * dx[o] + Wi2[i, a, 1] * dx[o + 1] + Wi2[i, a, 2] * dx[o + 2]
                    )
            alpha = np.inf
            for i in range(m):
                o = 3 * i
                alpha = min(alpha, _soc_step(x[o : o + 3], dx[o : o + 3]))
                alpha = min(alpha, _soc_step(z[o : o + 3], dz[o : o + 3]))
            if phase == 0:
                aa = min(1.0, alpha)
                gap_a = 0.0
                for a in range(n):
                    gap_a += (x[a] + aa * dx[a]) * (z[a] + aa * dz[a])
                sigma = min(1.0, max(0.0, gap_a / gap)) ** 3
                dxa[:] = dx
                dza[:] = dz
            else:
                alpha = min(1.0, 0.99 * alpha)
                for a in range(n):
                    x[a] += alpha * dx[a]
                    z[a] += alpha * dz[a]
    return f, last, found >= 0


@kernel
def _jacobi_eigh(A):
    """Return (eigenvalues ascending, eigenvectors as columns) of the symmetric A (Jacobi)."""
    n = A.shape[0]
    a = A.copy()
    U = np.eye(n)
    scale = 0.0
    for i in range(n):
        for j in range(n):
            scale += a[i, j] * a[i, j]
    for _ in range(60):  # cyclic sweeps (quadratic convergence)
        off = 0.0
        for i in range(n):
            for j in range(i + 1, n):
                off += a[i, j] * a[i, j]
        if off <= 1e-32 * scale:
            break
        for p in range(n - 1):
            for r in range(p + 1, n):
                apr = a[p, r]
                if apr == 0.0:
                    continue
                theta = (a[r, r] - a[p, p]) / (2.0 * apr)
                t = (1.0 if theta >= 0.0 else -1.0) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(n):  # A <- A J (columns p, r)
                    akp, akr = a[k, p], a[k, r]
                    a[k, p] = c * akp - s * akr
                    a[k, r] = s * akp + c * akr
                for k in range(n):  # A <- J^T A (rows p, r)
                    apk, ark = a[p, k], a[r, k]
                    a[p, k] = c * apk - s * ark
                    a[r, k] = s * apk + c * ark
                for k in range(n):
                    ukp, ukr = U[k, p], U[k, r]
                    U[k, p] = c * ukp - s * ukr
                    U[k, r] = s * ukp + c * ukr
    lam = np.empty(n)
    for i in range(n):
        lam[i] = a[i, i]
    order = np.argsort(lam)
    return lam[order], U[:, order].copy()


@kernel
def _pinv_kernel(N):
    """Return (pseudo-inverse of the PSD N, its numerical rank).

    First the inverse (`_spd_inverse`); if N is singular, an eigendecomposition with the
    relative eigenvalue threshold _RANK_TOL (nearly parallel slide equations make it nearly
    singular: the certification then decides).
    """
    n = N.shape[0]
    Ni, ok = _spd_inverse(N)
    if ok:
        return Ni, n
    lam, U = _jacobi_eigh(N)
    top = max(lam[n - 1], 1e-300)
    Ni = np.zeros((n, n))
    rank = 0
    for k in range(n):
        if lam[k] > _RANK_TOL * top:
            rank += 1
            for i in range(n):
                u = U[i, k] / lam[k]
                for j in range(n):
                    Ni[i, j] += u * U[j, k]
    return Ni, rank


@kernel
def _guess_solve(G, Lam, V_free, target, mode, d, mu):
    """Return the impulses f (m,3) of a mode guess (module docstring, step 2).

    f_i = T_i^T y_i and the guess's equations T_i (G_i V - target_i e_n) = 0: stick T = I,
    slide T = [(-μ d, 1); 0; 0], separate T = 0. V: their least-squares solution if they
    fix it, else the free directions follow the dynamics (penalty _PENALTY with _REFINE
    multiplier refinements); W = Λ^-1 (V - V_free), y its least-norm distribution.
    """
    m = mode.shape[0]
    nw = G.shape[1]
    T = np.zeros((m, 3, 3))
    for i in range(m):
        if mode[i] == _STICK:
            T[i, 0, 0] = T[i, 1, 1] = T[i, 2, 2] = 1.0
        elif mode[i] == _SLIDE:
            T[i, 0, 0] = -mu * d[i, 0]
            T[i, 0, 1] = -mu * d[i, 1]
            T[i, 0, 2] = 1.0
    A = np.zeros((3 * m, nw))
    c = np.zeros(3 * m)
    for i in range(m):
        for a in range(3):
            for b in range(3):
                t = T[i, a, b]
                if t != 0.0:
                    for j in range(nw):
                        A[3 * i + a, j] += t * G[3 * i + b, j]
            c[3 * i + a] = T[i, a, 2] * target[i]
    N = _mm(A.T.copy(), A)
    N_inv, rank = _pinv_kernel(N)
    Atc = _mtv(A, c)
    if rank == nw:  # the equations fix V: their least-squares solution
        V = _mv(N_inv, Atc)
        L, ok = _chol(Lam)
        W = _chol_solve(L, V - V_free)
    else:  # free directions follow the dynamics: penalty + multiplier refinement
        Li, ok = _spd_inverse(Lam)
        trace_N = 0.0
        trace_Li = 0.0
        for j in range(nw):
            trace_N += N[j, j]
            trace_Li += Li[j, j]
        if trace_N == 0.0:
            return np.zeros((m, 3))
        rho = _PENALTY * trace_Li / trace_N
        K = Li + rho * N
        L, ok = _chol(K)
        if not ok:  # not solvable: no guess (the certification rejects NaN)
            return np.full((m, 3), np.nan)
        b0 = _mv(Li, V_free) + rho * Atc
        V = _chol_solve(L, b0)
        lam = np.zeros(3 * m)
        for _ in range(_REFINE):
            lam += rho * (c - _mv(A, V))
            V = _chol_solve(L, b0 + _mtv(A, lam))
        W = _mv(Li, V - V_free)
    y = _mv(A, _mv(N_inv, W))  # least-norm distribution of the wrench over the equations
    f = np.zeros((m, 3))
    for i in range(m):
        for b in range(3):
            f[i, b] = y[3 * i] * T[i, 0, b] + y[3 * i + 1] * T[i, 1, b] + y[3 * i + 2] * T[i, 2, b]
    return f


@kernel
def _follow_slip(which, w, wt, new_mode, new_d, tol):
    """Sliding guesses follow their slip direction, or stick if the slip vanished (μ > 0)."""
    for i in range(which.shape[0]):
        if which[i]:
            if wt[i] <= tol:
                new_mode[i] = _STICK
            else:
                new_d[i, 0] = w[i, 0] / wt[i]
                new_d[i, 1] = w[i, 1] / wt[i]


@kernel
def _certify(f, w, mode, d, labels, n_g, tol, mu, mu_cone, mu_dual):
    """Return (KKT holds, next mode guess, next slide directions) (module docstring, 2)."""
    m = mode.shape[0]
    fmax = 0.0
    for i in range(m):
        for a in range(3):
            fmax = max(fmax, abs(f[i, a]))
    tol_f = tol * max(fmax, 1e-300)
    fn = f[:, 2].copy()
    ft = np.empty(m)
    wn = w[:, 2].copy()
    wt = np.empty(m)
    stick = np.empty(m, dtype=np.bool_)
    slide = np.empty(m, dtype=np.bool_)
    negative = np.empty(m, dtype=np.bool_)
    outside = np.empty(m, dtype=np.bool_)
    dual = np.empty(m, dtype=np.bool_)
    comp = np.empty(m, dtype=np.bool_)
    any_bad = False
    for i in range(m):
        for a in range(3):
            any_bad = any_bad or not (math.isfinite(f[i, a]) and math.isfinite(w[i, a]))
    if any_bad:  # a failed guess: no certificate, and no next guess
        return False, mode.copy(), d.copy()
    for i in range(m):
        ft[i] = math.hypot(f[i, 0], f[i, 1])
        wt[i] = math.hypot(w[i, 0], w[i, 1])
        stick[i] = mode[i] == _STICK
        slide[i] = mode[i] == _SLIDE
        negative[i] = (stick[i] or slide[i]) and fn[i] < 0.0  # Eq 82
        outside[i] = stick[i] and not negative[i] and ft[i] > mu_cone * fn[i]  # Eq 79
        dual[i] = wn[i] - mu_dual * wt[i] < -tol  # Eqs 83, 84: w in the dual cone
        fw = f[i, 0] * w[i, 0] + f[i, 1] * w[i, 1]
        comp[i] = abs(fw + f[i, 2] * w[i, 2]) > tol_f or fw > tol_f  # Eqs 84, 80
        any_bad = any_bad or negative[i] or outside[i] or dual[i] or comp[i]
    new_mode = mode.copy()
    new_d = d.copy()
    if not any_bad:
        return True, new_mode, new_d
    bad_slide = slide & ~negative & (dual | comp)
    if (negative | outside).any() and mu > 0.0:
        # A link whose sticking points need more friction in total than their total load
        # allows (|sum f_t| > μ sum f_n, whatever the distribution) slides.
        F = np.zeros((n_g, 3))
        for i in range(m):
            if stick[i]:
                for a in range(3):
                    F[labels[i], a] += f[i, a]
        over = np.empty(n_g, dtype=np.bool_)
        Ft = np.empty(n_g)
        for g in range(n_g):
            Ft[g] = math.hypot(F[g, 0], F[g, 1])
            over[g] = Ft[g] > mu_cone * F[g, 2]
        if over.any():
            # all its sticking points slide against the net friction (one direction:
            # nearly parallel directions would make the load distribution ill-posed)
            for i in range(m):
                g = labels[i]
                if stick[i] and over[g]:
                    new_mode[i] = _SLIDE
                    new_d[i, 0] = -F[g, 0] / max(Ft[g], 1e-300)
                    new_d[i, 1] = -F[g, 1] / max(Ft[g], 1e-300)
            _follow_slip(bad_slide, w, wt, new_mode, new_d, tol)
            return False, new_mode, new_d
    if bad_slide.any():  # first the slip directions (a turned d changes the loads)
        if mu > 0.0:
            _follow_slip(bad_slide, w, wt, new_mode, new_d, tol)
        return False, new_mode, new_d
    if negative.any():  # then the normal loads: these points separate
        for i in range(m):
            if negative[i]:
                new_mode[i] = _SEPARATE
        return False, new_mode, new_d
    changed = False
    for i in range(m):
        if outside[i]:  # sticking impulse outside its cone: slide against it
            changed = True
            new_mode[i] = _SLIDE
            new_d[i, 0] = -f[i, 0] / ft[i]
            new_d[i, 1] = -f[i, 1] / ft[i]
        if mode[i] == _SEPARATE and dual[i]:
            changed = True
            if wn[i] < 0.0:  # would penetrate: stick (normal only if μ = 0)
                new_mode[i] = _STICK if mu > 0.0 else _SLIDE
            else:  # would slide: slide along w_t
                new_mode[i] = _SLIDE
                new_d[i, 0] = w[i, 0] / wt[i]
                new_d[i, 1] = w[i, 1] / wt[i]
    if not changed and mu > 0.0:
        # only sticking residuals: the guess's equations are not a rigid motion of the
        # link (least-squares residual); its point nearest the friction limit slides
        ratio = np.empty(m)
        for i in range(m):
            ratio[i] = ft[i] / max(mu * fn[i], 1e-300) if stick[i] and fn[i] > 0.0 else -1.0
        for g in range(n_g):
            bad_g = False
            top = -np.inf
            for i in range(m):
                if stick[i] and labels[i] == g:
                    top = max(top, ratio[i])
                    bad_g = bad_g or dual[i] or comp[i]
            if not bad_g:
                continue
            for i in range(m):
                if stick[i] and labels[i] == g and ratio[i] >= top * (1.0 - 1e-3) and wt[i] > 0.0:
                    new_mode[i] = _SLIDE  # along its residual slip
                    new_d[i, 0] = w[i, 0] / wt[i]
                    new_d[i, 1] = w[i, 1] / wt[i]
    return False, new_mode, new_d


@kernel
def _wrap(x):
    """Return x wrapped to (-pi, pi] (the angle of exp(i x))."""
    return math.atan2(math.sin(x), math.cos(x))


@kernel
def _secant(mode, d, w, new_mode, new_d, has_prev, mode0, theta0, slip0):
    """Speed up slide directions d -> w_t / |w_t| by a secant step on each angle.

    A point sliding in this guess and the last (and in the next) gets the angle where the
    slip angle minus the slide angle, linear through its two values, vanishes (the fixed
    point alone converges linearly, often oscillating). Updates new_d; returns this
    guess's (slide angles, slip angles) for the next call.
    """
    m = mode.shape[0]
    theta = np.empty(m)
    slip = np.empty(m)
    for i in range(m):
        theta[i] = math.atan2(d[i, 1], d[i, 0])
        slip[i] = math.atan2(w[i, 1], w[i, 0])
    if has_prev:
        for i in range(m):
            if not (mode[i] == _SLIDE and mode0[i] == _SLIDE and new_mode[i] == _SLIDE):
                continue
            g0 = _wrap(slip0[i] - theta0[i])
            g1 = _wrap(slip[i] - theta[i])
            dg = g1 - g0
            dt = _wrap(theta[i] - theta0[i])
            if abs(dg) > 1e-12 and abs(g1) < 0.5 * np.pi:
                step = -g1 * dt / dg
                if abs(step) < 0.5 * np.pi:
                    t_new = theta[i] + step
                    new_d[i, 0] = math.cos(t_new)
                    new_d[i, 1] = math.sin(t_new)
    return theta, slip


@kernel
def _active_set(G, Lam, V_free, target, q, tol, labels, n_g, f, w, mu, mu_cone, mu_dual, guesses):
    """Return (f (m,3), guesses solved, ok): the active set's further guesses (step 2).

    Starts from the all-stick guess f, w (m,3) of `_twist` (not certified): each guess's
    modes follow from the conditions its predecessor violates (`_certify`), its slide
    directions from the slips (`_secant`); ok False after ``guesses`` guesses or a cycle.
    """
    m = labels.shape[0]
    mode = np.full(m, _STICK)
    d = np.zeros((m, 2))  # slide directions (unit, local tangent axes)
    ok, mode, d = _certify(f, w, mode, d, labels, n_g, tol, mu, mu_cone, mu_dual)
    if ok:  # the lean test of `_twist` is sufficient for all-stick
        return f, 1, True
    seen = np.empty((guesses + 1, m), dtype=np.int64)
    seen[0] = mode
    n_seen = 1
    mode0 = mode.copy()
    theta0 = np.zeros(m)
    slip0 = np.zeros(m)
    has_prev = False
    for k in range(2, guesses + 1):
        f = _guess_solve(G, Lam, V_free, target, mode, d, mu)
        w = _twist_velocities(G, Lam, q, f.ravel(), n_g)
        ok, new_mode, new_d = _certify(f, w, mode, d, labels, n_g, tol, mu, mu_cone, mu_dual)
        if ok:
            return f, k, True
        theta0, slip0 = _secant(mode, d, w, new_mode, new_d, has_prev, mode0, theta0, slip0)
        mode0 = mode.copy()
        has_prev = True
        same = True
        for i in range(m):
            same = same and new_mode[i] == mode[i]
        if not same:
            for s in range(n_seen):
                cycle = True
                for i in range(m):
                    cycle = cycle and seen[s, i] == new_mode[i]
                if cycle:
                    return f, k, False  # a cycle of guesses: the interior point decides
        seen[n_seen] = new_mode
        n_seen += 1
        mode, d = new_mode, new_d
    return f, guesses, False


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
