"""Sliding, rolling and twisting springs on contact pointers (Wada et al. 2007; Dominik &
Tielens 1997), as small jitted functions on 3-tuples.

Geometry (identical grains of radius r, reduced radius R = r/2). For a contact between grains
i and j, n_c = (x_j - x_i)/|x_j - x_i| points from i to j. The contact pointers n1 (fixed in
grain i) and n2 (fixed in grain j) are unit vectors set to n1 = n_c, n2 = -n_c when the
contact is made, and afterwards rotate with their grains.

Displacements and potentials (docs/physics.md, JKR constants; Wada et al. 2007 s2.2):

* rolling   xi   = R (n1 + n2),                          U_r = k_r |xi|^2 / 2
* sliding   zeta = w - (w.n_c) n_c,  w = r (n1 - n2),     U_s = k_s |zeta|^2 / 2
* twisting  phi  = integral of (omega_i - omega_j).n_c dt, U_t = k_t phi^2 / 2

Forces and torques are the exact derivatives of these potentials (derived here, not copied):
with dn1 = d(theta_i) x n1 and dn_c = (I - n_c n_c) dx_j / d,

* rolling:  T_i = -k_r R n1 x xi,         T_j = -k_r R n2 x xi
* sliding:  F_j = -F_i = k_s (w.n_c)/d zeta,
            T_i = -k_s r n1 x zeta,       T_j = +k_s r n2 x zeta
* twisting: T_i = -k_t phi n_c,           T_j = +k_t phi n_c

They conserve total linear and angular momentum exactly (the sliding torque sum
-k_s w x zeta = -k_s (w.n_c) n_c x zeta cancels the moment of the force pair). Seizinger's
DustSimulation evaluates the same expressions (its sliding force k_s r^2/d (dn.n_c) dn_perp,
rolling torque k_r R^2 n1 x n2).

Inelastic limits (pointer correction): when |zeta| > xi_s,crit, |xi| > xi_crit or |phi| > phi_c the
pointers (angle) are moved so that the displacement is back at the limit. The corrections below
are exact constructions on the unit sphere (pointer lengths stay 1):

* sliding: write n1 = c1 n_c + t1, n2 = -c2 n_c + t2 (t perpendicular to n_c); then
  zeta = r (t1 - t2). New tangential parts t1' - t2' = kappa (t1 - t2) and t1' + t2' = t1 + t2
  (tangential rolling part untouched), kappa = xi_s,crit/|zeta|, normal parts re-derived from
  unit length.
* rolling: with s = n1 + n2 and d = n1 - n2 (s.d = 0, |s|^2 + |d|^2 = 4): s' = lambda s,
  d' = mu d with mu = sqrt((4 - lambda^2 |s|^2)/|d|^2); n1' = (s' + d')/2, n2' = (s' - d')/2.

Which energy the correction releases is computed by the caller as the difference of the stored
spring energies before and after, so the bookkeeping is exact whatever small side effect a
correction has on the other spring.
"""
from __future__ import annotations

import math

from numba import njit


@njit(cache=True, nogil=True, error_model="numpy")
def dot(a, b):
    """Dot product of two 3-tuples."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True, nogil=True, error_model="numpy")
def cross(a, b):
    """Cross product a x b of two 3-tuples."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(cache=True, nogil=True, error_model="numpy")
def axpy(s, a, b):
    """s * a + b for 3-tuples."""
    return (s * a[0] + b[0], s * a[1] + b[1], s * a[2] + b[2])


@njit(cache=True, nogil=True, error_model="numpy")
def scale(s, a):
    """s * a."""
    return (s * a[0], s * a[1], s * a[2])


@njit(cache=True, nogil=True, error_model="numpy")
def normalized(a):
    """a / |a| (a must be non-zero)."""
    inv = 1.0 / math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    return (a[0] * inv, a[1] * inv, a[2] * inv)


@njit(cache=True, nogil=True, error_model="numpy")
def sliding_displacement(n1, n2, nc, r):
    """Return (zeta, w.n_c) for the sliding spring: w = r (n1 - n2), zeta = w - (w.n_c) n_c."""
    w = (r * (n1[0] - n2[0]), r * (n1[1] - n2[1]), r * (n1[2] - n2[2]))
    wn = dot(w, nc)
    return axpy(-wn, nc, w), wn


@njit(cache=True, nogil=True, error_model="numpy")
def rolling_displacement(n1, n2, red_r):
    """Rolling displacement xi = R (n1 + n2) [m], R the reduced radius."""
    return (red_r * (n1[0] + n2[0]), red_r * (n1[1] + n2[1]), red_r * (n1[2] + n2[2]))


@njit(cache=True, nogil=True, error_model="numpy")
def sliding_force_torques(n1, n2, zeta, wn, dist, r, k_s):
    """Sliding spring: force on j, torque on i, torque on j (see module docstring)."""
    c = k_s * wn / dist
    fj = scale(c, zeta)
    ti = scale(-k_s * r, cross(n1, zeta))
    tj = scale(k_s * r, cross(n2, zeta))
    return fj, ti, tj


@njit(cache=True, nogil=True, error_model="numpy")
def rolling_torques(n1, n2, xi, red_r, k_r):
    """Rolling spring: torques on i and j (T = -k_r R n x xi)."""
    c = -k_r * red_r
    return scale(c, cross(n1, xi)), scale(c, cross(n2, xi))


@njit(cache=True, nogil=True, error_model="numpy")
def _split(n, nc):
    c = dot(n, nc)
    return c, axpy(-c, nc, n)


@njit(cache=True, nogil=True, error_model="numpy")
def _rebuild(sign_c, t, nc):
    tt = dot(t, t)
    c = math.sqrt(max(0.0, 1.0 - tt))
    if sign_c < 0.0:
        c = -c
    return axpy(c, nc, t)


@njit(cache=True, nogil=True, error_model="numpy")
def slide_correct(n1, n2, nc, kappa):
    """Scale the sliding displacement by kappa (< 1) keeping the tangential rolling part."""
    c1, t1 = _split(n1, nc)
    c2, t2 = _split(n2, nc)
    a = 0.5 * (1.0 + kappa)
    b = 0.5 * (1.0 - kappa)
    t1n = (a * t1[0] + b * t2[0], a * t1[1] + b * t2[1], a * t1[2] + b * t2[2])
    t2n = (b * t1[0] + a * t2[0], b * t1[1] + a * t2[1], b * t1[2] + a * t2[2])
    return _rebuild(c1, t1n, nc), _rebuild(c2, t2n, nc)


@njit(cache=True, nogil=True, error_model="numpy")
def roll_correct(n1, n2, lam):
    """Scale the rolling displacement (n1 + n2) by lam (< 1) keeping unit pointers."""
    s = (n1[0] + n2[0], n1[1] + n2[1], n1[2] + n2[2])
    d = (n1[0] - n2[0], n1[1] - n2[1], n1[2] - n2[2])
    ss = dot(s, s)
    dd = dot(d, d)
    mu = math.sqrt(max(0.0, 4.0 - lam * lam * ss) / dd)
    n1n = (0.5 * (lam * s[0] + mu * d[0]), 0.5 * (lam * s[1] + mu * d[1]), 0.5 * (lam * s[2] + mu * d[2]))
    n2n = (0.5 * (lam * s[0] - mu * d[0]), 0.5 * (lam * s[1] - mu * d[1]), 0.5 * (lam * s[2] - mu * d[2]))
    return normalized(n1n), normalized(n2n)


@njit(cache=True, nogil=True, error_model="numpy")
def reanchor_free_rolling(n1, n2, nc):
    """Rolling disabled: set n1 = -n2 (no rolling displacement) keeping zeta exactly.

    Without a rolling spring the pair may roll freely; re-anchoring keeps the pointers on the
    contact so that the sliding spring stays well defined. No energy changes (zeta is kept).
    """
    c1, t1 = _split(n1, nc)
    c2, t2 = _split(n2, nc)
    t = (0.5 * (t1[0] - t2[0]), 0.5 * (t1[1] - t2[1]), 0.5 * (t1[2] - t2[2]))
    sgn = c1 + c2
    m = _rebuild(sgn, t, nc)
    return m, (-m[0], -m[1], -m[2])


@njit(cache=True, nogil=True, error_model="numpy")
def reanchor_free_sliding(n1, n2, nc):
    """Sliding disabled: align d = n1 - n2 with n_c (within the plane normal to s) keeping
    s = n1 + n2, hence the rolling displacement, exactly. No energy changes."""
    s = (n1[0] + n2[0], n1[1] + n2[1], n1[2] + n2[2])
    ss = dot(s, s)
    if ss > 0.0:
        sn = dot(nc, s) / ss
        u = axpy(-sn, s, nc)
    else:
        u = nc
    uu = dot(u, u)
    if uu == 0.0:
        return n1, n2
    mu = math.sqrt(max(0.0, 4.0 - ss) / uu)
    d = scale(mu, u)
    return ((0.5 * (s[0] + d[0]), 0.5 * (s[1] + d[1]), 0.5 * (s[2] + d[2])),
            (0.5 * (s[0] - d[0]), 0.5 * (s[1] - d[1]), 0.5 * (s[2] - d[2])))


@njit(cache=True, nogil=True, error_model="numpy")
def rotation_matrix(tx, ty, tz):
    """Rodrigues rotation matrix (row-major 9-tuple) for the rotation vector theta = omega dt.

    R = cos(t) I + (sin(t)/t) [theta]x + ((1 - cos t)/t^2) theta theta^T. For t^2 < 0.01 (the
    normal case, omega dt << 1) the three coefficients are evaluated from their Taylor series in
    t^2 truncated after the t^10 term (error < 1e-17); otherwise with sin/cos. The matrix is
    orthogonal to round-off, so rotated pointers keep unit length.
    """
    t2 = tx * tx + ty * ty + tz * tz
    if t2 < 0.01:
        c = 1.0 + t2 * (-0.5 + t2 * (1.0 / 24.0 + t2 * (-1.0 / 720.0 + t2 * (1.0 / 40320.0
                                                                              - t2 / 3628800.0))))
        s = 1.0 + t2 * (-1.0 / 6.0 + t2 * (1.0 / 120.0 + t2 * (-1.0 / 5040.0 + t2 * (1.0 / 362880.0
                                                                                   - t2 / 39916800.0))))
        k = 0.5 + t2 * (-1.0 / 24.0 + t2 * (1.0 / 720.0 + t2 * (-1.0 / 40320.0 + t2 * (1.0 / 3628800.0
                                                                                      - t2 / 479001600.0))))
    else:
        t = math.sqrt(t2)
        c = math.cos(t)
        s = math.sin(t) / t
        h = math.sin(0.5 * t)
        k = 2.0 * h * h / t2
    return (c + k * tx * tx, k * tx * ty - s * tz, k * tx * tz + s * ty,
            k * ty * tx + s * tz, c + k * ty * ty, k * ty * tz - s * tx,
            k * tz * tx - s * ty, k * tz * ty + s * tx, c + k * tz * tz)


@njit(cache=True, nogil=True, error_model="numpy")
def rotate_vector(n, tx, ty, tz):
    """Rotate n by the rotation vector theta = (tx, ty, tz) (angle |theta|, right-handed):
    n' = n + (sin t / t) theta x n + ((1 - cos t)/t^2) theta x (theta x n) (Rodrigues), with the
    same series/libm split as :func:`rotation_matrix`. Length is preserved to round-off."""
    t2 = tx * tx + ty * ty + tz * tz
    if t2 < 0.01:
        s = 1.0 + t2 * (-1.0 / 6.0 + t2 * (1.0 / 120.0 + t2 * (-1.0 / 5040.0 + t2 * (1.0 / 362880.0
                                                                                   - t2 / 39916800.0))))
        k = 0.5 + t2 * (-1.0 / 24.0 + t2 * (1.0 / 720.0 + t2 * (-1.0 / 40320.0 + t2 * (1.0 / 3628800.0
                                                                                      - t2 / 479001600.0))))
    else:
        t = math.sqrt(t2)
        s = math.sin(t) / t
        h = math.sin(0.5 * t)
        k = 2.0 * h * h / t2
    cx = ty * n[2] - tz * n[1]
    cy = tz * n[0] - tx * n[2]
    cz = tx * n[1] - ty * n[0]
    ddx = ty * cz - tz * cy
    ddy = tz * cx - tx * cz
    ddz = tx * cy - ty * cx
    return (n[0] + s * cx + k * ddx, n[1] + s * cy + k * ddy, n[2] + s * cz + k * ddz)


@njit(cache=True, nogil=True, error_model="numpy")
def renormalized(a):
    """a / |a| for |a| = 1 + O(1e-15), by one Newton step for 1/sqrt (no sqrt, no division)."""
    q = a[0] * a[0] + a[1] * a[1] + a[2] * a[2]
    g = 1.5 - 0.5 * q
    return (a[0] * g, a[1] * g, a[2] * g)
