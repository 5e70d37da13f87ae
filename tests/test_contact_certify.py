"""contact.certify: the KKT acceptance tests (Eqs 79-84) and the next guess of contact modes.

Private-kernel tests (certification has no public entry point of its own) against
independent references: the box's Q_1, q_1 built with numpy's dense solves, its certified
slide (closed form) obtained through `ImpulseSolver`, and the documented mode rules.
"""

import numpy as np
from test_contact_problem import (
    CORNERS,
    DFB_GRAVITY,
    H_BOX,
    J_BOX,
    ONE_BODY,
    SLIDE_DIRECTION,
    SLIDE_MU,
    SLIDE_V,
    UP,
)

from biped_drake.contact import ImpulseSolver, certify


def _box_slide_problem():
    """(Q_1, q_1, tol) of the sliding box by dense numpy (flat ground: local frames = W)."""
    rows = J_BOX.reshape(12, 6)
    Q = rows @ np.linalg.solve(H_BOX, rows.T)  # Eq 70
    q = rows @ (SLIDE_V + np.linalg.solve(H_BOX, DFB_GRAVITY))  # Eq 71, target 0 (λ = 0)
    return Q, q, 1e-8 * np.abs(q).max()  # ImpulseSolver's default tolerance, relative


def test_stick_certified_rejects_wrong_impulses():
    """A certified slide passes; the same impulses turned or scaled slightly do not.

    The compiled interior point's slide of the box (one active-set guess only, so the
    interior point decides): turning one corner's friction by 0.05 rad (still on its cone)
    or scaling all impulses by 1 + 1e-4 breaks complementarity (Eq 84) beyond the 1e-8
    relative tolerance.
    """
    solver = ImpulseSolver(SLIDE_MU, 0.0, max_active_set=1, interior_point=True)
    res = solver.solve(H_BOX, J_BOX, UP, SLIDE_V, DFB_GRAVITY, None, ONE_BODY, CORNERS)
    assert res.method == "interior_point" and 3 <= res.iterations < 50
    Q, q, tol = _box_slide_problem()
    margins = certify._margins(SLIDE_MU)

    def certified(f):
        return certify._stick_certified(f.reshape(4, 3), (Q @ f + q).reshape(4, 3), tol, *margins)

    f = res.impulse_C.ravel()
    assert certified(f)
    turned = f.reshape(4, 3).copy()
    c, s = np.cos(0.05), np.sin(0.05)
    turned[0, :2] = [c * turned[0, 0] - s * turned[0, 1], s * turned[0, 0] + c * turned[0, 1]]
    assert not certified(turned.ravel())
    assert not certified(f * (1.0 + 1e-4))
    pulling = f.reshape(4, 3).copy()
    pulling[0, 2] = -1e-6  # a pulling corner (Eq 82), whatever the velocities
    assert not certified(pulling.ravel())


def test_certify_slides_an_overloaded_link_along_its_slip():
    """A sticking link whose total friction exceeds μ times its load slides as one.

    The rule of `_certify` (and `_slide_links`): every sticking point of that link slides,
    along the direction opposite to the link's net friction (here the slip direction of the
    box, friction -(0.6, 0.8) per unit load with μ = 0.3).
    """
    mu_cone, mu_dual, _ = certify._margins(SLIDE_MU)
    f = np.tile([-SLIDE_DIRECTION[0], -SLIDE_DIRECTION[1], 1.0], (4, 1)) * 0.01  # [N s]
    w = np.zeros((4, 3))
    mode = np.full(4, certify._STICK)
    ok, new_mode, new_d = certify._certify(
        f, w, mode, np.zeros((4, 2)), np.zeros(4, dtype=np.int64), 1, 1e-12, SLIDE_MU, mu_cone,
        mu_dual,
    )  # fmt: skip
    assert not ok
    np.testing.assert_array_equal(new_mode, certify._SLIDE)
    np.testing.assert_allclose(new_d, np.tile(SLIDE_DIRECTION[:2], (4, 1)), rtol=0, atol=1e-15)
