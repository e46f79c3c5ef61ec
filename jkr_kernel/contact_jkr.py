"""JKR and Hertz normal contact laws (small jitted scalar functions).

Sign conventions: delta is the compression (2 r - distance; > 0 overlapping, < 0 stretched),
F is the normal force, positive when repulsive, and U(delta) the stored normal energy with
F = dU/d(delta) = -dU/d(distance).

JKR (docs/physics.md, JKR constants). With x = a/a0 and y = sqrt(x):

* eq. 8:  F/F_c = 4 (x^3 - x^(3/2)) = 4 (y^6 - y^3)
* eq. 9:  delta/delta_0 = 3 x^2 - 2 x^(1/2) = 3 y^4 - 2 y
* eq. 6 (dimensional form) follows with a0^3 = 9 pi gamma R^2 / E*, F_c = 3 pi gamma R.

The stable branch is y >= y_c = 6^(-1/3), where d(delta)/dy = delta_0 (12 y^3 - 2) >= 0; its
end y_c is the pull-off point under displacement control, delta = -delta_c with
delta_c/delta_0 = 3/(2 6^(1/3)) (the value the Wada codes use). Integrating F d(delta):

    U(y) = 4 F_c delta_0 [ (6/5) y^10 - 2 y^7 + (1/2) y^4 ] - U_touch,

with the zero of U put at touching (delta = 0, y^3 = 2/3), so that a contact is created with
zero stored energy. At breaking the stored energy is U(-delta_c) = 0.9355 F_c delta_c
(= U(-delta_c) - U(0)); the depth of the well measured from delta_0 is 1.5426 F_c delta_c,
the E_break = 1.54 F_c delta_c of eq. 10.

Load-controlled pull-off (``Effects(breaking="load")``, the JKR theory's pull-off under a
prescribed load, as LAMMPS GRANULAR's ``jkr`` breaks a contact): the tensile force is largest,
F = -F_c, at x = a/a0 = 4^(-1/3) (dF/dx = 0 in eq. 8), i.e. y_p = 4^(-1/6), where eq. 9 gives
delta = -delta_p with delta_p/delta_0 = 4^(-2/3) = 0.3969 (= 0.4807 delta_c). A contact broken
there has stored U(-delta_p) = 0.4620 F_c delta_c (= U(-delta_p) - U(0)).

Contact radius solve: f(y) = 3 y^4 - 2 y - d = 0 (d = delta/delta_0) on y >= y_c. f is convex
(f'' = 36 y^2 > 0) and increasing there, so Newton's method started from any point above the
root decreases monotonically onto it without overshoot. Two upper bounds are used and the
smaller one taken: y_q = y_c + sqrt(2 (d + d_c) / f''(y_c)) (f exceeds its quadratic Taylor
polynomial at y_c because f''' and f'''' are positive), which is accurate at the pull-off edge
where f'(y_c) = 0, and max(1, d^(1/4)) for large compression.
"""
from __future__ import annotations

import math

from numba import njit

Y_CRIT = 6.0 ** (-1.0 / 3.0)
D_CRIT = 1.5 * Y_CRIT               # delta_c / delta_0
Y_TOUCH = (2.0 / 3.0) ** (1.0 / 3.0)
_U_TOUCH = 1.2 * Y_TOUCH**10 - 2.0 * Y_TOUCH**7 + 0.5 * Y_TOUCH**4
_FPP_CRIT = 36.0 * Y_CRIT * Y_CRIT  # f''(y_c)
_U_CRIT_HAT = 4.0 * (1.2 * Y_CRIT**10 - 2.0 * Y_CRIT**7 + 0.5 * Y_CRIT**4 - _U_TOUCH)
_F_CRIT_HAT = 4.0 * (Y_CRIT**6 - Y_CRIT**3)  # F(-delta_c)/F_c = -5/9
Y_PULL = 4.0 ** (-1.0 / 6.0)        # sqrt(a/a0) at the load-controlled pull-off (F = -F_c)
D_PULL = 4.0 ** (-2.0 / 3.0)        # delta_p / delta_0 = -(3 Y_PULL^4 - 2 Y_PULL)


@njit(cache=True, nogil=True, error_model="numpy")
def jkr_y(d: float) -> float:
    """Return y = sqrt(a/a0) on the stable JKR branch for d = delta/delta_0 (eq. 9).

    Parameters
    ----------
    d : float
        Normalised compression; values below -delta_c/delta_0 are clamped to the pull-off edge.

    Returns
    -------
    float
        y in [6^(-1/3), inf).
    """
    if d <= -D_CRIT:
        return Y_CRIT
    yq = Y_CRIT + math.sqrt(2.0 * (d + D_CRIT) / _FPP_CRIT)
    yb = 1.0
    if d > 1.0:
        yb = math.sqrt(math.sqrt(d))
    y = yq if yq < yb else yb
    for _ in range(100):
        y3 = y * y * y
        f = 3.0 * y3 * y - 2.0 * y - d
        if f <= 0.0:
            break
        fp = 12.0 * y3 - 2.0
        step = f / fp
        y_new = y - step
        if y_new < Y_CRIT:
            y_new = Y_CRIT
        if y_new >= y or step <= 1e-16 * y:
            y = y_new
            break
        y = y_new
    return y


@njit(cache=True, nogil=True, error_model="numpy")
def jkr_y_warm(d: float, y0: float) -> float:
    """Same root as :func:`jkr_y`, started from a previous solution ``y0`` (time stepping).

    Plain Newton steps are taken while f'(y) = 12 y^3 - 2 >= 1 (away from the pull-off fold,
    where the quadratic-convergence constant f''/(2 f') <= 18 y^2 is bounded); the iteration stops
    once a step is below 1e-9 y, after which the error is below ~1e-17 y. Anywhere near the fold,
    or without a usable start, the monotone solver :func:`jkr_y` is used.
    """
    if d <= -D_CRIT:
        return Y_CRIT
    if not (y0 > Y_CRIT):
        return jkr_y(d)
    y = y0
    for _ in range(8):
        y3 = y * y * y
        fp = 12.0 * y3 - 2.0
        if fp < 1.0:
            return jkr_y(d)
        step = (3.0 * y3 * y - 2.0 * y - d) / fp
        y -= step
        if abs(step) < 1e-9 * y:
            return y
    return jkr_y(d)


@njit(cache=True, nogil=True, error_model="numpy")
def jkr_force_y(y: float, f_c: float) -> float:
    """Normal force F = 4 F_c (y^6 - y^3) [N] (eq. 8), positive repulsive."""
    y3 = y * y * y
    return 4.0 * f_c * (y3 * y3 - y3)


@njit(cache=True, nogil=True, error_model="numpy")
def jkr_energy_y(y: float, f_c: float, delta_0: float) -> float:
    """Stored normal energy U(y) [J] with U = 0 at touching (delta = 0)."""
    y2 = y * y
    y4 = y2 * y2
    y7 = y4 * y2 * y
    return 4.0 * f_c * delta_0 * (1.2 * y7 * y2 * y - 2.0 * y7 + 0.5 * y4 - _U_TOUCH)


@njit(cache=True, nogil=True, error_model="numpy")
def jkr_force(delta: float, f_c: float, delta_0: float) -> float:
    """JKR normal force at compression delta [m] (eqs. 6, 8, 9), stable branch."""
    return jkr_force_y(jkr_y(delta / delta_0), f_c)


@njit(cache=True, nogil=True, error_model="numpy")
def jkr_energy(delta: float, f_c: float, delta_0: float) -> float:
    """Stored JKR energy U(delta) [J], U(0) = 0, dU/d(delta) = F.

    Below -delta_c (only reached in the step a contact breaks) U is continued linearly with the
    force at the edge, which keeps dU/d(delta) = F continuous across the break step.
    """
    d = delta / delta_0
    if d < -D_CRIT:
        return f_c * delta_0 * (_U_CRIT_HAT + _F_CRIT_HAT * (d + D_CRIT))
    return jkr_energy_y(jkr_y(d), f_c, delta_0)


@njit(cache=True, nogil=True, error_model="numpy")
def jkr_contact_radius(delta: float, a0: float, delta_0: float) -> float:
    """Contact radius a = a0 y^2 [m] on the stable branch."""
    y = jkr_y(delta / delta_0)
    return a0 * y * y


@njit(cache=True, nogil=True, error_model="numpy")
def hertz_force(delta: float, e_star: float, red_radius: float) -> float:
    """Hertz force F = (4/3) E* sqrt(R) delta^(3/2) [N] (eq. 4); 0 for delta <= 0."""
    if delta <= 0.0:
        return 0.0
    return 4.0 / 3.0 * e_star * math.sqrt(red_radius) * delta * math.sqrt(delta)


@njit(cache=True, nogil=True, error_model="numpy")
def hertz_energy(delta: float, e_star: float, red_radius: float) -> float:
    """Hertz elastic energy U = (8/15) E* sqrt(R) delta^(5/2) [J]."""
    if delta <= 0.0:
        return 0.0
    return 8.0 / 15.0 * e_star * math.sqrt(red_radius) * delta * delta * math.sqrt(delta)


def jkr_equilibrium_stiffness(f_c: float, delta_0: float) -> float:
    """k_n0 = dF/d(delta) at delta_0 = 1.2 F_c / delta_0 [N/m] (from eqs. 8, 9 at a = a0)."""
    return 1.2 * f_c / delta_0
