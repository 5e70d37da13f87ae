"""Foot placement and ankle (CoP) offsets over a few steps under bounds: a small QP per plane.

Eq 39 places the next foot by state feedback on the DIPM error e(k) = x(k) - x^cmd(k),
x = [p_c, pdot_c, p_g]; in the lateral plane its gains are large (about 10 m/m on the COM
position and 2 m per m/s on its velocity: the poles at 0.3), so a lateral push of 1 N s asks
for a landing centimetres inward, across the stance sole. The reach clamp
(`walking.setup.min_step_width`: the soles' width + 1 cm, 1 cm of room inward of the
nominal 0.12 m) then cuts that step and leaves the error to the next one, which Eq 39 again
answers for one step only; the clamped loop can diverge in an oscillation of growing steps.

Here the lateral landings u_0 (this step's), u_1, ..., u_{N-1} are chosen together, and
with the ankle strategy (`cop_limit` > 0) so are offsets c_0, ..., c_{N-1} of each step's
pendulum pivot from the stance sole's centre (the centre of pressure the posture
controller then tracks: `control.reference`). A pivot moved by c over a step acts as
a stance foot moved by c does, so with delta_j = u_j - u_j^cmd the error follows Eq 38
exactly (the commanded gait is an orbit of it):

    e_{j+1} = A e_j + B delta_j + E c_j,   E = A[:, 2] (the pivot's column of A),

and e_j is linear in (delta, c). The QP is

    min  sum_{j=1..N} w_j e_j^T S e_j + r |delta|^2 + r_c |c|^2                  (1)
    s.t. w_min <= sigma_j (u_j - u_{j-1}) <= w_max,  j = 0..N-1,  u_{-1} = p_g(k)
         |c_j| <= c_max

(S = diag(1, 1/omega^2, 1) weighs the COM position, its velocity as a distance and the
foot; w_j = 1, the last one `terminal`; sigma_j the side of landing j). Only u_0 and c_0 are
used; the next decision solves again from the state then (receding horizon).

Why the ankle input: the step-to-step map amplifies errors by e^(omega T) ~ 10 per step,
and landings alone must undo that while 1 cm of inward room is all the soles leave. A
tracking error of 0.5 mm per step then grows into centimetres of lateral COM error when the
inner bound binds (a linear-model Monte Carlo in docs/decisions.md: 36 mm median worst error
with landings only, 1.5 mm with c_max = 2 cm); on Drake's SAP plant the landings-only loop
walks in a growing three-step oscillation. c_max leaves the ZMP margin: the sole's half
width less c_max stays between the pivot and the sole's edge.

The Hessian is constant: built once, the state enters the linear term and the bounds only.
The QP (N or 2N variables, 2N or 4N rows) is solved by the certified active-set solver
(`control.qp_active_set`); it is always feasible (each step's bound is relative to the one
before, c = 0 is inside its box), so a failure to certify is an error, never a silent
answer.

The sagittal plane (plane 0) is the same program in x with sigma_j = 1 and the bounds
-+max_step_length on each step (the DIPM's and the step adjustment's reach), and the
planner's constant step disturbance estimate w (its `compensation` for Eq 39) in the
predictions: e_j gains sum_{m<j} A^m w.

Frames: world W, the plane's coordinate (y lateral, x sagittal) [m, m/s]. Imports: numpy,
biped_drake.control (dipm, qp_active_set).
"""

from __future__ import annotations

import math

import numpy as np

from biped_drake.control.dipm import FootPlacementPlanner
from biped_drake.control.qp_active_set import NEED_SOLVER, solve_qp
from biped_drake.rotation import turn_xy

__all__ = ["StepPlacement"]


class StepPlacement:
    """Landing points (and pivot offsets) of one plane over `horizon` steps under bounds, (1).

    planner: the FootPlacementPlanner whose DIPM (A, B, omega) and commanded gait are used;
    horizon N >= 1 steps; terminal weight w_N and input weight r [1/m^2 of the cost's units]
    > 0; lateral_width (w_min, w_max) [m] the bounds of sigma_j (u_j - u_{j-1}) (default:
    the planner's clamp; sagittal: -+ its max_step_length); cop_limit c_max [m] >= 0 the
    pivot offsets' bound (0: landings only) and cop_weight r_c > 0 their weight; plane 1
    (lateral, y) or 0 (sagittal, x).
    """

    def __init__(
        self,
        planner: FootPlacementPlanner,
        horizon: int = 3,
        terminal: float = 10.0,
        input_weight: float = 0.1,
        lateral_width: tuple[float, float] | None = None,
        cop_limit: float = 0.0,
        cop_weight: float = 1.0,
        plane: int = 1,
    ):
        if plane not in (0, 1):
            raise ValueError(f"plane must be 0 (sagittal, x) or 1 (lateral, y), got {plane!r}")
        if lateral_width is None:
            if plane == 1:
                lateral_width = planner.lateral_width
            elif planner.max_step_length is not None:
                lateral_width = (-planner.max_step_length, planner.max_step_length)
        if lateral_width is None:
            raise ValueError("lateral_width (the reach's bounds on each step) is needed")
        lo, hi = (float(w) for w in lateral_width)
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
            raise ValueError(f"lateral_width must be (w_min, w_max), w_min <= w_max, got "
                             f"{lateral_width!r}")  # fmt: skip
        N = int(horizon)
        if N < 1 or N != horizon:
            raise ValueError(f"horizon must be an integer >= 1, got {horizon!r}")
        for name, value in (
            ("terminal", terminal), ("input_weight", input_weight), ("cop_weight", cop_weight)
        ):  # fmt: skip
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {value!r}")
        if not (math.isfinite(cop_limit) and cop_limit >= 0.0):
            raise ValueError(f"cop_limit must be finite and >= 0, got {cop_limit!r}")
        self.planner, self.horizon, self.plane = planner, N, plane
        self.lateral_width = (lo, hi)
        self.cop_limit = float(cop_limit)
        M = N if cop_limit > 0.0 else 0  # pivot offsets c_0..c_{M-1}
        n = N + M
        A, B = planner.A, planner.B
        E = A[:, 2].copy()
        S = np.diag([1.0, 1.0 / planner.omega**2, 1.0])
        # e_j = Phi_j e_0 + Gam_j z (j = 1..N), z = [delta; c]
        self._Phi = np.stack([np.linalg.matrix_power(A, j) for j in range(1, N + 1)])
        # a constant step disturbance w adds Psi_j w, Psi_j = sum_{m<j} A^m, to e_j
        self._Psi = np.cumsum(np.stack([np.eye(3)] + list(self._Phi[:-1])), axis=0)
        self._Gam = np.zeros((N, 3, n))
        for j in range(N):
            for i in range(j + 1):
                A_ji = np.linalg.matrix_power(A, j - i)
                self._Gam[j, :, i] = A_ji @ B
                if M:
                    self._Gam[j, :, N + i] = A_ji @ E
        w = np.ones(N)
        w[-1] = float(terminal)
        self._WS = w[:, None, None] * S  # (N, 3, 3)
        H = np.diag(np.r_[np.full(N, float(input_weight)), np.full(M, float(cop_weight))])
        for j in range(N):
            H += self._Gam[j].T @ self._WS[j] @ self._Gam[j]
        self._Q = 2.0 * H  # solve_qp's form: 1/2 z^T Q z - c^T z
        # Rows: sigma_j (d_j - d_{j-1}) <= w_max - sigma_j b_j and -sigma_j (d_j - d_{j-1})
        # <= -(w_min - sigma_j b_j), b_j the commanded step; then +-c_j <= c_max.
        self._D = np.eye(N) - np.eye(N, k=-1)
        self._box = np.vstack([np.eye(M, n, N), -np.eye(M, n, N)])
        self._N, self._M = N, M
        self._guess = np.zeros(2 * n, dtype=bool)
        self._z = np.zeros(n)
        self._lam = np.zeros(2 * n)

    def solve(
        self, k: int, p_cy: float, v_cy: float, p_gy: float, shift_y: float = 0.0, w=None,
        heading: float | None = None,
    ):  # fmt: skip
        """Return (u_0 [m] (W), c_0 [m]): the landing point of step k's swing foot and the
        offset of step k's pivot from the stance sole's centre (0 without cop_limit), in the
        plane's coordinate (y lateral, x sagittal).

        p_cy [m], v_cy [m/s] the COM and p_gy [m] the stance foot at the step's start; the
        command is shifted by shift_y [m] (the step adjustments so far); w (3,) a constant
        step disturbance of Eq 38 in the predictions (None: zero). heading psi [rad] (a
        steered gait): every coordinate, the commanded gait's too, is of the frame W turned
        by psi about z (the landing's heading frame: x forward, y left); the bounds of the
        later steps act on their deviations from the commanded steps, each of those
        measured in its own step's heading frame.
        """
        planner, N, M = self.planner, self._N, self._M
        rows = np.stack([self._command(k + j, heading) for j in range(N + 1)])
        e0 = np.array([p_cy - shift_y, v_cy, p_gy - shift_y]) - rows[0]
        c = np.zeros(N + M)
        for j in range(N):
            e_j = self._Phi[j] @ e0 if w is None else self._Phi[j] @ e0 + self._Psi[j] @ w
            c -= 2.0 * self._Gam[j].T @ self._WS[j] @ e_j
        u_cmd = rows[1:, 2] + shift_y  # commanded landings of steps k+1..k+N, W
        base = np.diff(np.r_[p_gy, u_cmd])  # commanded step j from the actual stance
        if heading is not None:  # the later steps' bounds in their own heading frames
            for j in range(1, N):
                d = planner.command(k + 1 + j)[:, 2] - planner.command(k + j)[:, 2]
                base[j] = turn_xy(d, -planner.gait.step_heading(k + 1 + j))[self.plane]
        if self.plane == 1:
            sigma = np.array([planner.gait.support_sign(k + 1 + j) for j in range(N)], float)
        else:
            sigma = np.ones(N)
        lo, hi = self.lateral_width
        SD = np.hstack([sigma[:, None] * self._D, np.zeros((N, M))])
        A = np.vstack([SD, -SD, self._box])
        b = np.r_[hi - sigma * base, -(lo - sigma * base), np.full(2 * M, self.cop_limit)]
        code = solve_qp(self._Q, c, A, b, self._guess, self._z, self._lam)
        if code == NEED_SOLVER:
            raise RuntimeError(
                f"StepPlacement: the step {k} placement QP was not certified (e0 = {e0})"
            )
        return float(u_cmd[0] + self._z[0]), float(self._z[N]) if M else 0.0

    def _command(self, k: int, heading: float | None) -> np.ndarray:
        """Return the commanded DIPM state (3,) of step k in this plane: of W, or of W turned
        by heading [rad] (its rows x, y turned back by -heading)."""
        rows = self.planner.command(k)  # (2, 3): x, y rows of [p_c, pdot_c, p_g]
        return rows[self.plane] if heading is None else turn_xy(rows, -heading)[self.plane]

    def landing(self, k: int, p_cy: float, v_cy: float, p_gy: float, shift_y: float = 0.0):
        """Return the landing point [m] (W, the plane's coordinate) of the swing foot of step
        k: u_0 of (1) (`solve`'s first value)."""
        return self.solve(k, p_cy, v_cy, p_gy, shift_y)[0]
