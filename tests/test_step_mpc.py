"""control.step_mpc: the lateral placement QP (1) against references built independently.

References: the cost of (1) evaluated by stepping Eq 38 forward (not the module's stacked
matrices), minimized by linear least squares when no bound binds and by Drake's
MathematicalProgram (Clarabel) under the bounds.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.solvers import ClarabelSolver, MathematicalProgram, SolverOptions

from biped_drake.config import WalkConfig
from biped_drake.control import step_mpc
from biped_drake.control.dipm import FootPlacementPlanner
from biped_drake.control.qp_active_set import NEED_SOLVER
from biped_drake.control.step_mpc import StepPlacement
from biped_drake.walking.setup import make_setup


@pytest.fixture(scope="module")
def planner():
    return make_setup(WalkConfig()).planner


def _residuals(planner, k, e0, N, terminal, r):
    """Return (M (R, N), m (R,)): the weighted residuals of (1) are M d + m, each column of
    M from stepping Eq 38 with a unit input (the cost is linear-quadratic in d)."""
    A, B, om = planner.A, planner.B, planner.omega
    s = np.sqrt([1.0, 1.0 / om**2, 1.0])

    def rows(d, e):
        out = []
        for j in range(N):
            e = A @ e + B * d[j]
            w = np.sqrt(terminal if j == N - 1 else 1.0)
            out.append(w * s * e)
        out.append(np.sqrt(r) * d)
        return np.concatenate(out)

    m = rows(np.zeros(N), e0)
    M = np.column_stack([rows(np.eye(N)[i], np.zeros(3)) for i in range(N)])
    return M, m


def _state(planner, k, rng, scale):
    cmd = planner.command(k)[1]
    return cmd + rng.normal(size=3) * scale * np.array([0.01, 0.05, 0.005])


def test_unbounded_answer_is_the_least_squares_minimizer(planner):
    """With bounds far away the first landing is the least-squares minimizer's (1e-12 m)."""
    free = FootPlacementPlanner(planner.gait, lateral_width=(-10.0, 10.0))
    mpc = StepPlacement(free, horizon=3, terminal=10.0, input_weight=0.1)
    rng = np.random.default_rng(0)
    for _ in range(40):
        k = int(rng.integers(2, 12))
        x = _state(free, k, rng, 1.0)
        M, m = _residuals(free, k, x - free.command(k)[1], 3, 10.0, 0.1)
        d = np.linalg.lstsq(M, -m, rcond=None)[0]
        u = mpc.landing(k, x[0], x[1], x[2])
        assert u == pytest.approx(free.command(k + 1)[1, 2] + d[0], abs=1e-12)


def test_bounded_answer_is_clarabels_and_inside_the_bounds(planner):
    """Under the soles' bound (pushed states that make it bind), the landing equals
    Clarabel's solution of the same program (1e-6 m: its tolerance) and lies inside the
    bounds (1e-12 m); the bound binds in most of these cases."""
    lo, hi = 0.11, 0.36  # the soles' bound of the step adjustment (walking.setup)
    mpc = StepPlacement(planner, horizon=3, lateral_width=(lo, hi))
    rng = np.random.default_rng(1)
    binding = 0
    for _ in range(40):
        k = int(rng.integers(2, 12))
        x = _state(planner, k, rng, 4.0)
        shift = float(rng.normal() * 0.01)
        u = mpc.landing(k, x[0], x[1], x[2], shift)
        xs = x - np.array([shift, 0.0, shift])
        M, m = _residuals(planner, k, xs - planner.command(k)[1], 3, 10.0, 0.1)
        prog = MathematicalProgram()
        d = prog.NewContinuousVariables(3, "d")
        prog.AddQuadraticCost(2 * M.T @ M, 2 * M.T @ m, m @ m, d, is_convex=True)
        u_cmd = np.array([planner.command(k + 1 + j)[1, 2] for j in range(3)]) + shift
        prev = x[2]
        for j in range(3):
            sigma = float(planner.gait.support_sign(k + 1 + j))
            step = u_cmd[j] + d[j] - prev
            prog.AddLinearConstraint(sigma * step >= lo)
            prog.AddLinearConstraint(sigma * step <= hi)
            prev = u_cmd[j] + d[j]
        result = ClarabelSolver().Solve(prog)
        assert result.is_success()
        ref = u_cmd[0] + result.GetSolution(d)[0]
        assert u == pytest.approx(ref, abs=1e-6)
        sigma0 = float(planner.gait.support_sign(k + 1))
        gap = sigma0 * (u - x[2])
        assert lo - 1e-12 <= gap <= hi + 1e-12
        binding += gap < lo + 1e-9
    assert binding >= 10


def test_bad_arguments_and_an_uncertified_solve(planner, monkeypatch):
    with pytest.raises(ValueError, match="lateral_width"):
        StepPlacement(FootPlacementPlanner(planner.gait))
    with pytest.raises(ValueError, match="lateral_width"):
        StepPlacement(planner, lateral_width=(0.2, 0.1))
    with pytest.raises(ValueError, match="horizon"):
        StepPlacement(planner, horizon=0)
    with pytest.raises(ValueError, match="terminal"):
        StepPlacement(planner, terminal=0.0)
    mpc = StepPlacement(planner)
    monkeypatch.setattr(step_mpc, "solve_qp", lambda *args: NEED_SOLVER)
    with pytest.raises(RuntimeError, match="not certified"):
        mpc.landing(4, 0.0, 0.2, -0.06)


def _pivot_cost(planner, k, x, shift, d, c, plane=1, w=None, terminal=10.0, r=0.1, r_c=1.0):
    """Return the cost (1) of landings d and pivot offsets c (3,) each, by stepping Eq 38
    with the pivot moved by c_j (the stance foot p_g + c_j), not the module's E column, and
    the step disturbance w (3,) added at each step."""
    A, B, om = planner.A, planner.B, planner.omega
    s = np.diag([1.0, 1.0 / om**2, 1.0])
    e = x - np.array([shift, 0.0, shift]) - planner.command(k)[plane]
    cost = r * d.dot(d) + r_c * c.dot(c)
    for j in range(3):
        moved = e + np.array([0.0, 0.0, 1.0]) * c[j]
        e = A @ moved + B * d[j] + (0.0 if w is None else w)
        cost = cost + (terminal if j == 2 else 1.0) * e.dot(s @ e)
    return cost


def _step_rows(planner, k, x, shift, d, plane=1):
    """Return sigma_j (u_j - u_{j-1}) (3,) of landings d: the steps' signed widths (plane 1)
    or lengths (plane 0, sigma = 1)."""
    u = np.array([planner.command(k + 1 + j)[plane, 2] for j in range(3)]) + shift + d
    sigma = np.array([float(planner.gait.support_sign(k + 1 + j)) for j in range(3)])
    return (sigma if plane == 1 else 1.0) * np.diff(np.r_[x[2], u])


def _program_with_pivots(planner, k, x, shift, lo, hi, c_max, plane=1, w=None):
    """Return Clarabel's (d, c) of (1) with pivot offsets, from `_pivot_cost`."""
    prog = MathematicalProgram()
    d = prog.NewContinuousVariables(3, "d")
    c = prog.NewContinuousVariables(3, "c")
    prog.AddQuadraticCost(_pivot_cost(planner, k, x, shift, d, c, plane, w), is_convex=True)
    for row in _step_rows(planner, k, x, shift, d, plane):
        prog.AddLinearConstraint(row >= lo)
        prog.AddLinearConstraint(row <= hi)
    prog.AddBoundingBoxConstraint(-c_max, c_max, c)
    options = SolverOptions()  # tight: the pushed states' cost spans ~6 decades
    for name in ("tol_gap_abs", "tol_gap_rel", "tol_feas", "tol_ktratio"):
        options.SetOption(ClarabelSolver.id(), name, 1e-12)
    result = ClarabelSolver().Solve(prog, None, options)
    assert result.is_success()
    return result.GetSolution(d), result.GetSolution(c)


# numpy's float/object-array products warn on pydrake Expressions (the values are right)
@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")
@pytest.mark.parametrize("plane", [1, 0])
def test_pivot_offsets_are_the_optimum_inside_their_box(planner, plane):
    """With the ankle strategy (cop_limit 2 cm lateral, 4 cm sagittal) the module's
    (landings, pivot offsets) are feasible (1e-12 m) and cost no more than Clarabel's
    solution of the program written independently (`_pivot_cost`, with a random step
    disturbance w in the sagittal plane; 1e-12 relative), and Clarabel's point lies within
    the distance its cost excess allows by strong convexity (1e-9 m slack for its
    feasibility): for a strictly convex QP that makes them the optimum. Both bounds bind in
    some of these pushed states."""
    if plane == 1:
        lo, hi, c_max, scale = 0.11, 0.36, 0.02, 4.0
    else:
        lo, hi, c_max, scale = -0.3, 0.3, 0.04, 20.0
    mpc = StepPlacement(planner, horizon=3, lateral_width=(lo, hi), cop_limit=c_max, plane=plane)
    lam_min = np.linalg.eigvalsh(0.5 * mpc._Q).min()  # the cost's Hessian is Q / 2
    rng = np.random.default_rng(2)
    at_box = at_reach = 0
    for _ in range(40):
        k = int(rng.integers(2, 12))
        x = planner.command(k)[plane] + rng.normal(size=3) * scale * np.array([0.01, 0.05, 0.005])
        shift = float(rng.normal() * 0.01)
        w = None if plane == 1 else rng.normal(size=3) * np.array([0.002, 0.01, 0.0])
        u, c0 = mpc.solve(k, x[0], x[1], x[2], shift, w)
        d, c = mpc._z[:3].copy(), mpc._z[3:].copy()
        assert u == planner.command(k + 1)[plane, 2] + shift + d[0] and c0 == c[0]
        rows = _step_rows(planner, k, x, shift, d, plane)
        assert np.all(rows >= lo - 1e-12) and np.all(rows <= hi + 1e-12)
        assert np.all(np.abs(c) <= c_max + 1e-12)
        d_ref, c_ref = _program_with_pivots(planner, k, x, shift, lo, hi, c_max, plane, w)
        cost, cost_ref = (_pivot_cost(planner, k, x, shift, a, b, plane, w) for a, b in
                          ((d, c), (d_ref, c_ref)))  # fmt: skip
        assert cost <= cost_ref * (1.0 + 1e-12)
        # strong convexity: f(z_ref) - f(z*) >= lambda_min |z_ref - z*|^2 (z_ref feasible to
        # Clarabel's 1e-12), so Clarabel's cost excess bounds its distance from the optimum
        dist = np.linalg.norm(np.r_[d, c] - np.r_[d_ref, c_ref])
        assert dist <= np.sqrt(max(cost_ref - cost, 0.0) / lam_min) + 1e-9
        # a second solve starts from the first's active set (another path: rounding)
        assert mpc.solve(k, x[0], x[1], x[2], shift, w)[0] == pytest.approx(u, abs=1e-14)
        at_box += abs(c0) > c_max - 1e-9
        at_reach += rows[0] < lo + 1e-9 or rows[0] > hi - 1e-9
    assert at_box >= 5 and at_reach >= 3


def test_pivot_offsets_keep_the_lateral_error_small_under_tracking_noise(planner):
    """Eq 38 in closed loop with a random error of (0.5 mm, 1 mm/s, 0.3 mm) per step, the
    size of the walk's one-step prediction residual on the SAP plant: with landings only the
    soles' inner bound binds and the lateral COM error reaches centimetres; with pivot
    offsets (2 cm) it stays within a few millimetres (seeded; the worst of 10 walks of 60
    steps)."""
    lat = (0.11, 0.36)
    noise = np.array([0.0005, 0.001, 0.0003])
    worst = {}
    for c_max in (0.0, 0.02):
        mpc = StepPlacement(planner, horizon=3, lateral_width=lat, cop_limit=c_max)
        E = planner.A[:, 2]
        peak = 0.0
        for seed in range(10):
            rng = np.random.default_rng(seed)
            y = planner.command(0)[1].copy()
            for k in range(60):
                peak = max(peak, abs(y[0] - planner.command(k)[1, 0]))
                u, c0 = mpc.solve(k, *y)
                y = planner.A @ y + planner.B * u + E * c0 + rng.normal(size=3) * noise
        worst[c_max] = peak
    assert worst[0.0] > 0.02
    assert worst[0.02] < 0.005


def test_cop_limit_is_checked(planner):
    for bad in (-0.01, float("nan")):
        with pytest.raises(ValueError, match="cop_limit"):
            StepPlacement(planner, lateral_width=(0.11, 0.36), cop_limit=bad)
    with pytest.raises(ValueError, match="plane"):
        StepPlacement(planner, lateral_width=(0.11, 0.36), plane=2)
    with pytest.raises(ValueError, match="cop_weight"):
        StepPlacement(planner, lateral_width=(0.11, 0.36), cop_limit=0.02, cop_weight=0.0)
    free = StepPlacement(planner, lateral_width=(0.11, 0.36))
    assert free.solve(4, 0.0, 0.2, -0.06)[1] == 0.0
