"""KKT acceptance of candidate impulses (paper Eqs 79-84, exact cone) and the next mode guess.

Every answer of the compiled methods (`active_set`, `interior_point`) is used only when it
passes these tests, point by point with f = (f_t1, f_t2, f_n) and w = Q_1 f + q_1 the
points' velocities: f in the cone (||f_t|| <= μ f_n to 1e-9 relative, f_n >= 0; Eqs 69, 79,
82), w in the dual cone (w_n - μ ||w_t|| >= -tol; Eq 83), complementarity |f . w| <= tol
|f|_max (Eq 84) and friction against the slip (f_t . w_t <= tol |f|_max; Eq 80), with tol =
``tolerance`` |q_1|_max; then f is optimal (the problem is convex). `_certify` also reads
the next guess of contact modes (stick, slide, separate) off the violated conditions.
Imports: numpy, math, biped_drake._jit.
"""

from __future__ import annotations

import math

import numpy as np

from biped_drake._jit import kernel

_STICK, _SLIDE, _SEPARATE = 0, 1, 2  # contact modes of a guess (int codes in numba arrays)


def _margins(mu: float) -> tuple[float, float, float]:
    """Return (mu_cone, mu_dual, w_factor) of the certificates for the friction μ.

    mu_cone, mu_dual: μ widened / narrowed by 1e-9 relative (the cone and dual cone to
    rounding); w_factor: |w|_max <= tol w_factor certifies sticking impulses at once, since
    then |f . w| <= sqrt(3) |f|_max |w|_max and the dual-cone slack is >= -(1 + sqrt(2) μ)
    |w|_max (`_stick_certified`).
    """
    return mu * (1.0 + 1e-9), mu * (1.0 - 1e-9), 1.0 / max(3.0, 1.0 + np.sqrt(2.0) * mu)


@kernel
def _in_cones(f, mu_cone):  # pragma: no cover - compiled
    """Return True if every f_i = (f_t1, f_t2, f_n) has ||f_t||^2 <= (mu_cone f_n)^2 (Eq 69)."""
    mu2 = mu_cone * mu_cone
    for i in range(f.shape[0] // 3):
        a, b, c = f[3 * i], f[3 * i + 1], f[3 * i + 2]
        if a * a + b * b - mu2 * c * c > 0.0:
            return False
    return True


@kernel
def _stick_certified(f, w, tol, mu_cone, mu_dual, w_factor):  # pragma: no cover - compiled
    """Return True if impulses f (m,3) and velocities w (m,3) meet Eqs 79-84 (module doc).

    The lean test of a guess without modes (all stick, or an interior-point iterate).
    """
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
def _violations(f, w, mode, tol, mu_cone, mu_dual):  # pragma: no cover - compiled
    """Return (ft, wt, negative, outside, dual, comp, any): the conditions each point violates.

    ft, wt: |f_t|, |w_t|; negative: a loaded point pulls (Eq 82); outside: a sticking
    impulse leaves its cone (Eq 79); dual: w leaves the dual cone (Eqs 83, 84); comp:
    complementarity or friction against the slip fails (Eqs 84, 80).
    """
    m = mode.shape[0]
    fmax = 0.0
    for i in range(m):
        for a in range(3):
            fmax = max(fmax, abs(f[i, a]))
    tol_f = tol * max(fmax, 1e-300)
    ft = np.empty(m)
    wt = np.empty(m)
    negative = np.empty(m, dtype=np.bool_)
    outside = np.empty(m, dtype=np.bool_)
    dual = np.empty(m, dtype=np.bool_)
    comp = np.empty(m, dtype=np.bool_)
    any_bad = False
    for i in range(m):
        ft[i] = math.hypot(f[i, 0], f[i, 1])
        wt[i] = math.hypot(w[i, 0], w[i, 1])
        stick = mode[i] == _STICK
        negative[i] = (stick or mode[i] == _SLIDE) and f[i, 2] < 0.0
        outside[i] = stick and not negative[i] and ft[i] > mu_cone * f[i, 2]
        dual[i] = w[i, 2] - mu_dual * wt[i] < -tol
        fw = f[i, 0] * w[i, 0] + f[i, 1] * w[i, 1]
        comp[i] = abs(fw + f[i, 2] * w[i, 2]) > tol_f or fw > tol_f
        any_bad = any_bad or negative[i] or outside[i] or dual[i] or comp[i]
    return ft, wt, negative, outside, dual, comp, any_bad


@kernel
def _follow_slip(which, w, wt, new_mode, new_d, tol):  # pragma: no cover - compiled
    """Sliding guesses follow their slip direction, or stick if the slip vanished (μ > 0)."""
    for i in range(which.shape[0]):
        if which[i]:
            if wt[i] <= tol:
                new_mode[i] = _STICK
            else:
                new_d[i, 0] = w[i, 0] / wt[i]
                new_d[i, 1] = w[i, 1] / wt[i]


@kernel
def _slide_links(f, mode, labels, n_g, mu_cone, new_mode, new_d):  # pragma: no cover - compiled
    """Slide every link whose sticking points need more friction in total than their load.

    |sum f_t| > μ sum f_n means the link slides whatever the distribution: all its sticking
    points slide against the net friction (one direction: nearly parallel directions would
    make the load distribution ill-posed). Return True if some link does.
    """
    m = mode.shape[0]
    F = np.zeros((n_g, 3))
    for i in range(m):
        if mode[i] == _STICK:
            for a in range(3):
                F[labels[i], a] += f[i, a]
    over = np.empty(n_g, dtype=np.bool_)
    Ft = np.empty(n_g)
    for g in range(n_g):
        Ft[g] = math.hypot(F[g, 0], F[g, 1])
        over[g] = Ft[g] > mu_cone * F[g, 2]
    if not over.any():
        return False
    for i in range(m):
        g = labels[i]
        if mode[i] == _STICK and over[g]:
            new_mode[i] = _SLIDE
            new_d[i, 0] = -F[g, 0] / max(Ft[g], 1e-300)
            new_d[i, 1] = -F[g, 1] / max(Ft[g], 1e-300)
    return True


@kernel
def _slide_nearest_limit(
    f, w, ft, wt, mode, labels, n_g, mu, dual, comp, new_mode, new_d
):  # pragma: no cover - compiled
    """Slide each bad link's sticking point nearest its friction limit along its slip.

    Used when only the sticking equations fail: they are not a rigid motion of the link
    (a least-squares residual).
    """
    m = mode.shape[0]
    ratio = np.empty(m)
    for i in range(m):
        stick = mode[i] == _STICK
        ratio[i] = ft[i] / max(mu * f[i, 2], 1e-300) if stick and f[i, 2] > 0.0 else -1.0
    for g in range(n_g):
        bad_g = False
        top = -np.inf
        for i in range(m):
            if mode[i] == _STICK and labels[i] == g:
                top = max(top, ratio[i])
                bad_g = bad_g or dual[i] or comp[i]
        if not bad_g:
            continue
        for i in range(m):
            if (
                mode[i] == _STICK
                and labels[i] == g
                and ratio[i] >= top * (1.0 - 1e-3)
                and wt[i] > 0.0
            ):
                new_mode[i] = _SLIDE
                new_d[i, 0] = w[i, 0] / wt[i]
                new_d[i, 1] = w[i, 1] / wt[i]


@kernel
def _certify(f, w, mode, d, labels, n_g, tol, mu, mu_cone, mu_dual):  # pragma: no cover - compiled
    """Return (KKT holds, next mode guess, next slide directions) of a mode guess.

    f, w (m,3): the guess's impulses and velocities; mode (m,) its modes, d (m,2) its slide
    directions (unit, local tangent axes). The next guess repairs the violations in this
    order (`_violations`): a link with too little friction in total slides as one
    (`_slide_links`); sliding points follow their slip (`_follow_slip`); pulling points
    separate; a sticking impulse outside its cone slides against it, a separated point that
    would penetrate sticks and one that would slide slides along w_t; residuals of the
    sticking equations alone slide the point nearest its limit (`_slide_nearest_limit`).
    """
    m = mode.shape[0]
    for i in range(m):
        for a in range(3):
            if not (math.isfinite(f[i, a]) and math.isfinite(w[i, a])):
                return False, mode.copy(), d.copy()  # a failed guess: no next guess
    ft, wt, negative, outside, dual, comp, any_bad = _violations(f, w, mode, tol, mu_cone, mu_dual)
    new_mode = mode.copy()
    new_d = d.copy()
    if not any_bad:
        return True, new_mode, new_d
    slide = mode == _SLIDE
    bad_slide = slide & ~negative & (dual | comp)
    if (negative | outside).any() and mu > 0.0:
        if _slide_links(f, mode, labels, n_g, mu_cone, new_mode, new_d):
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
            if w[i, 2] < 0.0:  # would penetrate: stick (normal only if μ = 0)
                new_mode[i] = _STICK if mu > 0.0 else _SLIDE
            else:  # would slide: slide along w_t
                new_mode[i] = _SLIDE
                new_d[i, 0] = w[i, 0] / wt[i]
                new_d[i, 1] = w[i, 1] / wt[i]
    if not changed and mu > 0.0:
        _slide_nearest_limit(f, w, ft, wt, mode, labels, n_g, mu, dual, comp, new_mode, new_d)
    return False, new_mode, new_d
