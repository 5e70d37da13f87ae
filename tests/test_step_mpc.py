"""control.step_mpc: the lateral placement QP (1) against references built independently.

References: the cost of (1) evaluated by stepping Eq 38 forward (not the module's stacked
matrices), minimized by linear least squares when no bound binds and by Drake's
MathematicalProgram (Clarabel) under the bounds.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.solvers import ClarabelSolver, MathematicalProgram

from biped_drake.config import WalkConfig
from biped_drake.control import step_mpc
from biped_drake.control.dipm import FootPlacementPlanner
from biped_drake.control.qp_active_set import NEED_SOLVER
from biped_drake.control.step_mpc import LateralPlacement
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
    mpc = LateralPlacement(free, horizon=3, terminal=10.0, input_weight=0.1)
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
    mpc = LateralPlacement(planner, horizon=3, lateral_width=(lo, hi))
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
        LateralPlacement(FootPlacementPlanner(planner.gait))
    with pytest.raises(ValueError, match="lateral_width"):
        LateralPlacement(planner, lateral_width=(0.2, 0.1))
    with pytest.raises(ValueError, match="horizon"):
        LateralPlacement(planner, horizon=0)
    with pytest.raises(ValueError, match="terminal"):
        LateralPlacement(planner, terminal=0.0)
    mpc = LateralPlacement(planner)
    monkeypatch.setattr(step_mpc, "solve_qp", lambda *args: NEED_SOLVER)
    with pytest.raises(RuntimeError, match="not certified"):
        mpc.landing(4, 0.0, 0.2, -0.06)
