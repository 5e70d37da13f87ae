"""contact.active_set: the exact shortcuts (stick/separate, the active set on the twist form).

Reached through `ImpulseSolver` options (stick_shortcut, active_set, max_active_set) on the
box of tests/test_contact_problem.py, against closed forms and Clarabel; the inverses the
active set keeps for itself are checked against numpy.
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
    M,
    assert_kkt,
)

from biped_drake.contact import ImpulseSolver


def test_separating_points_get_the_zero_impulse_exactly():
    """A box leaving the ground: the zero impulse certifies at once (no solve), v_+ = v_free.

    Every point's velocity w = q_1 is in its dual cone (it separates), which is the whole
    KKT certificate of f = 0 (Eqs 82-84); Clarabel's solution of the same is zero to its
    tolerance only.
    """
    v = np.array([0.3, -0.2, 0.5, 0.4, -0.1, 0.2])  # up at 0.5 m/s, a little rotation
    res = ImpulseSolver(0.5, 0.3).solve(H_BOX, J_BOX, UP, v, DFB_GRAVITY)
    assert res.method == "stick"
    np.testing.assert_array_equal(res.impulse_W, 0.0)
    np.testing.assert_allclose(
        res.v_plus, v + np.linalg.solve(H_BOX, DFB_GRAVITY), rtol=0, atol=1e-15
    )
    slow = ImpulseSolver(0.5, 0.3, stick_shortcut=False).solve(H_BOX, J_BOX, UP, v, DFB_GRAVITY)
    assert slow.method == "clarabel"
    np.testing.assert_allclose(slow.v_plus, res.v_plus, rtol=0, atol=REL)


def test_stick_shortcut_agrees_with_clarabel():
    """The all-sticking shortcut, when accepted, gives Clarabel's v_+ and contact wrench.

    Tolerances: Clarabel's solution to its relative tolerance 1e-8 (v_+ 1e-7 [m/s], the
    wrench 1e-8 [N s] at these ~0.05 scales).
    """
    v = np.array([0.01, 0.0, -0.05, 0.0, 0.1, 0.0])
    fast = ImpulseSolver(1.0, 0.0).solve(H_BOX, J_BOX, UP, v, DFB_GRAVITY)
    slow = ImpulseSolver(1.0, 0.0, stick_shortcut=False).solve(H_BOX, J_BOX, UP, v, DFB_GRAVITY)
    assert fast.method == "stick" and slow.method == "clarabel"
    np.testing.assert_allclose(fast.v_plus, slow.v_plus, atol=1e-7)
    wrench = lambda r: np.concatenate(  # noqa: E731
        [r.impulse_W.sum(0), np.cross(CORNERS, r.impulse_W).sum(0)]
    )
    np.testing.assert_allclose(wrench(fast), wrench(slow), atol=1e-8)


@pytest.mark.parametrize("interior_point", [False, True])
@pytest.mark.parametrize("max_active_set", [1, 3])
def test_active_set_slides_the_box(max_active_set, interior_point):
    """With its rigid group given, the active set solves the box's slide exactly (guesses >= 2).

    The closed form of test_sliding_on_cone_boundary: all 4 corners slide on the cone
    boundary (the stick guess has too little friction in total: the whole box slides).
    With one guess only (the sticking one) it cannot: the compiled interior-point solve
    certifies the slide when enabled (Clarabel is then not needed), else Clarabel does.
    """
    solver = ImpulseSolver(
        SLIDE_MU, 0.0, max_active_set=max_active_set, interior_point=interior_point
    )
    p_W = CORNERS + [0.2, -0.1, 0.3]  # any common offset: the groups' own positions
    res = solver.solve(H_BOX, J_BOX, UP, SLIDE_V, DFB_GRAVITY, None, ONE_BODY, p_W)
    fallback = "interior_point" if interior_point else "clarabel"
    assert res.method == ("active_set" if max_active_set > 1 else fallback)
    if res.method == "active_set":
        assert res.iterations >= 2  # the all-stick guess was rejected
    assert solver.num_clarabel == (1 if res.method == "clarabel" else 0)
    # the slide guess (not pinned: penalty + refinement) to ~1e-10, the interior point to
    # its certification tolerance
    np.testing.assert_allclose(
        res.v_plus, SLIDE_V_PLUS, atol=(1e-8 if max_active_set > 1 else REL) * SLIDE_VT
    )
    assert_kkt(J_BOX, UP, SLIDE_V, res, SLIDE_MU, 0.0, H_BOX, DFB_GRAVITY, SLIDE_VT, M * SLIDE_VT)


def test_all_stick_guess_certifies_rest_and_rejects_slide():
    """The twist form's first guess (all stick) is certified for the resting box, not the slide.

    Without the stick shortcut and with one guess only: at rest the active set answers in
    one guess (v_+ = 0 to rounding); sliding, the guess has too little friction in total, so
    it is rejected and Clarabel answers.
    """
    solver = ImpulseSolver(
        SLIDE_MU, 0.0, stick_shortcut=False, max_active_set=1, interior_point=False
    )
    rest = solver.solve(H_BOX, J_BOX, UP, np.zeros(6), DFB_GRAVITY, None, ONE_BODY, CORNERS)
    assert rest.method == "active_set" and rest.iterations == 1
    np.testing.assert_allclose(rest.v_plus, 0.0, rtol=0, atol=1e-15)  # [m/s], rounding
    v0 = np.concatenate([SLIDE_V[:3] / SLIDE_VT, np.zeros(3)])  # 1 m/s along (0.6, 0.8)
    slide = solver.solve(H_BOX, J_BOX, UP, v0, DFB_GRAVITY, None, ONE_BODY, CORNERS)
    assert slide.method == "clarabel" and solver.num_active_set == 1
