"""contact.interior_point: the compiled interior point (Eqs 69-71), opt-in before Clarabel.

Reached through `ImpulseSolver(interior_point=True)` (and ``max_interior_point``) on random
two-foot problems and the sliding box of tests/test_contact_problem.py, against Clarabel,
an independent velocity-form reference and the closed form.
"""

import numpy as np
import pytest
from test_contact_problem import (
    CORNERS,
    DFB_GRAVITY,
    H_BOX,
    J_BOX,
    ONE_BODY,
    REL,
    SLIDE_MU,
    SLIDE_V,
    SLIDE_V_PLUS,
    SLIDE_VT,
    UP,
    assert_kkt,
    random_problem,
    velocity_dual,
)

from biped_drake.contact import ImpulseSolver, certify, interior_point


@pytest.mark.parametrize("seed", range(6))
def test_interior_point_agrees_with_clarabel(seed):
    """Random two-foot problems: the compiled interior point's certified v_+ is Clarabel's.

    Both solve Eqs 69-71 to the relative KKT tolerance 1e-8; v_+ of such solutions agrees
    to ~sqrt(1e-8) relative (3e-5 V, as in test_random_problems_kkt_and_dual_reference),
    with Clarabel's and with the independent velocity-form reference at 1e-12.
    """
    rng = np.random.default_rng(100 + seed)
    H, J, normals, v, dfb, groups, p_W = random_problem(rng)
    mu, lam = 0.6, 0.4
    bias = rng.uniform(0.0, 0.05, J.shape[0])
    fast = ImpulseSolver(mu, lam, interior_point=True).solve(
        H, J, normals, v, dfb, bias, groups, p_W
    )
    slow = ImpulseSolver(mu, lam, stick_shortcut=False, active_set=False).solve(
        H, J, normals, v, dfb, bias, groups, p_W
    )
    assert fast.method == "interior_point" and slow.method == "clarabel"
    V = np.abs(fast.v_plus).max() + np.abs(v).max()
    P = np.abs(fast.impulse_W).max() + 1e-3
    assert_kkt(J, normals, v, fast, mu, lam, H, dfb, V, P, bias)
    np.testing.assert_allclose(fast.v_plus, slow.v_plus, atol=3e-5 * V)
    ref = velocity_dual(H, J, normals, v, dfb, mu, fast.target)
    np.testing.assert_allclose(fast.v_plus, ref, atol=3e-5 * V)


def test_interior_point_without_certificate_falls_back_to_clarabel():
    """An interior-point solve that never certifies (2 iterations) is not used: Clarabel is.

    Its iterates are only tested from the fourth on, so with max_interior_point = 2 it
    reports failure; the step is then Clarabel's, with the closed-form slide of the box
    (to Clarabel's accuracy, REL). With the default 50 iterations it certifies.
    """
    slow = ImpulseSolver(SLIDE_MU, 0.0, max_active_set=1, interior_point=True, max_interior_point=2)
    res = slow.solve(H_BOX, J_BOX, UP, SLIDE_V, DFB_GRAVITY, None, ONE_BODY, CORNERS)
    assert res.method == "clarabel" and slow.num_interior_point == 0
    np.testing.assert_allclose(res.v_plus, SLIDE_V_PLUS, atol=REL * SLIDE_VT)
    fast = ImpulseSolver(SLIDE_MU, 0.0, max_active_set=1, interior_point=True)
    res = fast.solve(H_BOX, J_BOX, UP, SLIDE_V, DFB_GRAVITY, None, ONE_BODY, CORNERS)
    assert res.method == "interior_point" and fast.num_interior_point == 1


def test_interior_point_zero_load_is_zero_impulse():
    """No load at all (q_1 = 0): the interior point returns the zero impulse at once.

    A private-kernel test against the closed form (f = 0): through `ImpulseSolver` the
    shortcuts certify zero loads before the interior point is reached.
    """
    mu_cone, mu_dual, _ = certify._margins(0.5)
    f, iterations, ok = interior_point._interior_point(
        np.eye(12), np.zeros(12), 0.5, 0.0, mu_cone, mu_dual, 1.0, 50, 2
    )
    assert ok and iterations == 0
    np.testing.assert_array_equal(f, 0.0)


def test_soc_step_reaches_the_cone_boundary():
    """_soc_step: u + a du is on the second-order cone's boundary, inside before (a < inf).

    A private-kernel test against the cone's definition (u_0 >= ||(u_1, u_2)||) on seeded
    random interior points and directions; 1e-12 relative: rounding of the quadratic's roots.
    """
    rng = np.random.default_rng(7)
    hits = 0
    for _ in range(200):
        u = np.array([1.0, *rng.uniform(-0.7, 0.7, 2)])
        du = rng.normal(size=3)
        a = interior_point._soc_step(u, du)
        if not np.isfinite(a):  # the ray stays inside: check far along it
            x = u + 1e6 * du
            assert x[0] >= np.hypot(x[1], x[2]) * (1.0 - 1e-12)
            continue
        hits += 1
        x = u + a * du
        assert a > 0.0 and abs(x[0] - np.hypot(x[1], x[2])) <= 1e-12 * np.abs(x).max()
        y = u + 0.999 * a * du
        assert y[0] > np.hypot(y[1], y[2])
    assert hits > 100  # most random directions leave the cone
