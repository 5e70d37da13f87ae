"""Lateral foot placement over a few steps under the soles' bound: a small QP (extension).

Eq 39 places the next foot by state feedback on the DIPM error e(k) = x(k) - x^cmd(k),
x = [p_c, pdot_c, p_g]; in the lateral plane its gains are large (about 10 m/m on the COM
position and 2 m per m/s on its velocity: the poles at 0.3), so a lateral push of 1 N s asks
for a landing centimetres inward, across the stance sole. The reach clamp
(`walking.setup.min_step_width`: the soles' width + 1 cm, 1 cm of room inward of the
nominal 0.12 m) then cuts that step and leaves the error to the next one, which Eq 39 again
answers for one step only; the clamped loop can diverge in an oscillation of growing steps.

Here the lateral landings u_0 (this step's), u_1, ..., u_{N-1} are chosen together. With
delta_j = u_j - u_j^cmd, the error follows Eq 38 exactly (the commanded gait is an orbit of
it): e_{j+1} = A e_j + B delta_j, so e_j = A^j e_0 + sum_{i<j} A^(j-1-i) B delta_i, and

    min_delta  sum_{j=1..N} w_j e_j^T S e_j + r |delta|^2                        (1)
    s.t.       w_min <= sigma_j (u_j - u_{j-1}) <= w_max,  j = 0..N-1,  u_{-1} = p_g(k)

(S = diag(1, 1/omega^2, 1) weighs the COM position, its velocity as a distance and the
foot; w_j = 1, the last one `terminal`; sigma_j the side of landing j). Only u_0 is used;
the next decision solves again from the state then (receding horizon). The Hessian is
constant: built once, the state enters the linear term and the bounds only. The QP (N
variables, 2N rows) is solved by the certified active-set solver
(`control.qp_active_set`); it is always feasible (each step's bound is relative to the one
before), so a failure to certify is an error, never a silent answer.

Frames: world W, lateral coordinate y [m, m/s]. Imports: numpy, biped_drake.control
(dipm, qp_active_set).
"""

from __future__ import annotations

import math

import numpy as np

from biped_drake.control.dipm import FootPlacementPlanner
from biped_drake.control.qp_active_set import NEED_SOLVER, solve_qp

__all__ = ["LateralPlacement"]


class LateralPlacement:
    """Lateral landing points over `horizon` steps under the planner's lateral bounds, (1).

    planner: the FootPlacementPlanner whose DIPM (A, B, omega) and commanded gait are used;
    horizon N >= 1 steps; terminal weight w_N and input weight r [1/m^2 of the cost's units]
    > 0; lateral_width (w_min, w_max) [m] the bounds (default: the planner's clamp).
    """

    def __init__(
        self,
        planner: FootPlacementPlanner,
        horizon: int = 3,
        terminal: float = 10.0,
        input_weight: float = 0.1,
        lateral_width: tuple[float, float] | None = None,
    ):
        if lateral_width is None:
            lateral_width = planner.lateral_width
        if lateral_width is None:
            raise ValueError("lateral_width (the reach's lateral bounds) is needed")
        lo, hi = (float(w) for w in lateral_width)
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
            raise ValueError(f"lateral_width must be (w_min, w_max), w_min <= w_max, got "
                             f"{lateral_width!r}")  # fmt: skip
        N = int(horizon)
        if N < 1 or N != horizon:
            raise ValueError(f"horizon must be an integer >= 1, got {horizon!r}")
        for name, value in (("terminal", terminal), ("input_weight", input_weight)):
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {value!r}")
        self.planner, self.horizon = planner, N
        self.lateral_width = (lo, hi)
        A, B = planner.A, planner.B
        S = np.diag([1.0, 1.0 / planner.omega**2, 1.0])
        # e_j = Phi_j e_0 + Gam_j delta (j = 1..N)
        self._Phi = np.stack([np.linalg.matrix_power(A, j) for j in range(1, N + 1)])
        self._Gam = np.zeros((N, 3, N))
        for j in range(N):
            for i in range(j + 1):
                self._Gam[j, :, i] = np.linalg.matrix_power(A, j - i) @ B
        w = np.ones(N)
        w[-1] = float(terminal)
        self._WS = w[:, None, None] * S  # (N, 3, 3)
        H = float(input_weight) * np.eye(N)
        for j in range(N):
            H += self._Gam[j].T @ self._WS[j] @ self._Gam[j]
        self._Q = 2.0 * H  # solve_qp's form: 1/2 d^T Q d - c^T d
        # Rows of the bounds on d: sigma_j (d_j - d_{j-1}) <= w_max - sigma_j b_j and
        # -sigma_j (d_j - d_{j-1}) <= -(w_min - sigma_j b_j), b_j the commanded step.
        D = np.eye(N) - np.eye(N, k=-1)
        self._D = D
        self._guess = np.zeros(2 * N, dtype=bool)
        self._d = np.zeros(N)
        self._lam = np.zeros(2 * N)

    def landing(self, k: int, p_cy: float, v_cy: float, p_gy: float, shift_y: float = 0.0):
        """Return the lateral landing point y [m] (W) of the swing foot of step k: u_0 of (1).

        p_cy [m], v_cy [m/s] the COM and p_gy [m] the stance foot at the step's start; the
        command is shifted laterally by shift_y [m] (the step adjustments so far).
        """
        planner, N = self.planner, self.horizon
        cmd = np.stack([planner.command(k + j)[1] for j in range(N + 1)])  # (N+1, 3), y rows
        e0 = np.array([p_cy - shift_y, v_cy, p_gy - shift_y]) - cmd[0]
        c = np.zeros(N)
        for j in range(N):
            c -= 2.0 * self._Gam[j].T @ self._WS[j] @ (self._Phi[j] @ e0)
        u_cmd = cmd[1:, 2] + shift_y  # commanded landings of steps k+1..k+N, W
        base = np.diff(np.r_[p_gy, u_cmd])  # commanded step j from the actual stance
        sigma = np.array([planner.gait.support_sign(k + 1 + j) for j in range(N)], float)
        lo, hi = self.lateral_width
        A = np.vstack([sigma[:, None] * self._D, -sigma[:, None] * self._D])
        b = np.r_[hi - sigma * base, -(lo - sigma * base)]
        code = solve_qp(self._Q, c, A, b, self._guess, self._d, self._lam)
        if code == NEED_SOLVER:
            raise RuntimeError(
                f"LateralPlacement: the step {k} placement QP was not certified (e0 = {e0})"
            )
        return float(u_cmd[0] + self._d[0])
