"""Effect-specialised time-step kernel (TEMPLATE).

This file is not imported directly by the simulation: ``codegen.py`` copies it, replacing the
block between the ``# <<spec>>`` markers with the constants of one effect set, and imports the
copy as its own module. Numba freezes module-level constants at compile time and prunes the
dead ``if FLAG:`` branches, so each effect set is a separately compiled (and disk-cached) kernel
with no runtime effect switches in the hot loops; the column constants give each set a contact
table without columns for disabled effects.

Parallel structure (no races, deterministic): the pair loop runs over blocks of contacts and
writes only its own contacts' rows; the grain loop runs over blocks of grains and sums, for each
grain, its own contacts (a per-grain slot list) in slot order. Global sums are formed per block
and the block results are added in block order, so results are bit-for-bit independent of the
thread count.

Time integration: velocity Verlet (kick-drift-kick) for translation and rotation; during the
drift each grain's contact pointers are rotated by the exact rotation exp(omega dt) (Rodrigues),
which is the exact flow of the free rotation of a sphere, so the scheme stays second order and
time reversible.
"""
import math
from collections import namedtuple

import numpy as np
from numba import njit, prange

from jkr_kernel.contact_jkr import (D_PULL, hertz_energy, hertz_force, jkr_energy, jkr_force_y,
                                    jkr_y_warm)
from jkr_kernel.neighbors import build_half_list
from jkr_kernel.params import (BLOCK, PAR_MIN, D_BREAK, D_DAMP, D_FORM, D_ROLL, D_SLIDE, D_TWIST,
                               FLAG_BROKEN, FLAG_FRESH, FLAG_LIVE, FLAG_NEW, K_BROKEN, K_FORMED,
                               K_NPAIR, K_REBUILDS, K_STEP, NCHAN, P_BETA, P_CUTOFF, P_DELTA0,
                               P_DELTAC, P_DT, P_ESTAR, P_ETA, P_FC, P_FORM, P_GSTAR, P_GX, P_GY,
                               P_GZ, P_HALF_SKIN2, P_INERTIA, P_KR, P_KS, P_KT, P_MASS,
                               P_MAX_OVERLAP, P_MU, P_PAR, P_PHIC, P_RADIUS, P_RED_M, P_RED_R,
                               P_XIR2, P_XIS2, S_CODE, S_DONE, S_INDEX, S_INDEX2, ST_NAN, ST_OK,
                               ST_OVERLAP, W_AXIS, W_BETA, W_ESTAR, W_GSTAR, W_MU, W_POS, W_SIDE)
from jkr_kernel.tangential import (cross, dot, reanchor_free_rolling, renormalized,
                                   reanchor_free_sliding, roll_correct, rolling_displacement,
                                   rolling_torques, rotate_vector, slide_correct,
                                   sliding_displacement, sliding_force_torques)

# <<spec>>
# defaults (overwritten by codegen): all JKR effects, no damping, no gravity
HERTZ = False
ROLLING = True
SLIDING = True
TWISTING = True
DAMPING = False
GRAVITY = False
POINTERS = True
HISTORY = False
TORQUES = True
WALL = False
WALL_FRICTION = False
BREAK_LOAD = False
C_F = 0
C_Y = 3
C_TI = 4
C_TJ = 7
C_N1 = 10
C_N2 = 13
C_PHI = 16
C_XI = -1
C_FD = -1
C_FT = -1
C_TT = -1
C_EBRK = 17
C_DF = 18
C_DR = 19
C_DS = 20
C_DT = 21
C_DD = -1
NC = 22
WS_FD = 0
WS_DD = 1
WS_XI = -1
WS_FT = -1
WS_TT = -1
WS_DS = -1
WS_EB = -1
WS_IN = -1
WC = 2
# <</spec>>

SQRT_5_6 = math.sqrt(5.0 / 6.0)
#: columns of the step's compact copy of each contact's force on i and torques on i and j
#: (see :func:`pair_forces`)
PF_COLS = 9 if TORQUES else 3


# ============================================================================ small helpers
@njit(cache=True, nogil=True, error_model="numpy")
def _vec(a, row, c):
    return (a[row, c], a[row, c + 1], a[row, c + 2])


@njit(cache=True, nogil=True, error_model="numpy")
def _put(a, row, c, v):
    a[row, c] = v[0]
    a[row, c + 1] = v[1]
    a[row, c + 2] = v[2]


@njit(cache=True, nogil=True, error_model="numpy")
def _nblocks(n):
    return (n + BLOCK - 1) // BLOCK


@njit(cache=True, nogil=True, error_model="numpy")
def _pf_rows(npair):
    """Rows of the compact force table for npair contacts (room for 1/8 more to be made)."""
    return npair + npair // 8 + 1024


@njit(cache=True, nogil=True, error_model="numpy")
def _parallel(n, params):
    """Enter a parallel region only for enough work: waking worker threads costs far more
    than a few blocks of work, and on a busy machine a descheduled worker stalls the region.
    params[P_PAR] is set by the caller from numba.get_num_threads() (calling that inside the
    kernel would make it uncacheable)."""
    return n >= PAR_MIN and params[P_PAR] > 0.0


@njit(cache=True, nogil=True, error_model="numpy")
def _sr_energy(n1, n2, nc, params):
    """Sliding + rolling spring energy (the two springs a pointer correction can change)."""
    e = 0.0
    if SLIDING:
        z, _wn = sliding_displacement(n1, n2, nc, params[P_RADIUS])
        e += 0.5 * params[P_KS] * dot(z, z)
    if ROLLING:
        xi = rolling_displacement(n1, n2, params[P_RED_R])
        e += 0.5 * params[P_KR] * dot(xi, xi)
    return e


@njit(cache=True, nogil=True, error_model="numpy")
def _normal_energy(delta, params):
    if HERTZ:
        return hertz_energy(delta, params[P_ESTAR], params[P_RED_R])
    return jkr_energy(delta, params[P_FC], params[P_DELTA0])


# ============================================================================ drift
@njit(cache=True, nogil=True, error_model="numpy")
def _kick_drift_block(b, x, v, w, f, t, xref, blkmax, blkbad, params):
    n = x.shape[0]
    lo = b * BLOCK
    hi = min(n, lo + BLOCK)
    dt = params[P_DT]
    half_kick_v = 0.5 * dt / params[P_MASS]
    half_kick_w = 0.5 * dt / params[P_INERTIA]
    most = 0.0
    bad = -1
    for i in range(lo, hi):
        for d in range(3):
            v[i, d] += half_kick_v * f[i, d]
            x[i, d] += dt * v[i, d]
        if TORQUES:
            for d in range(3):
                w[i, d] += half_kick_w * t[i, d]
        dx = x[i, 0] - xref[i, 0]
        dy = x[i, 1] - xref[i, 1]
        dz = x[i, 2] - xref[i, 2]
        d2 = dx * dx + dy * dy + dz * dz
        if d2 > most:
            most = d2
        if bad < 0 and not math.isfinite(d2 + w[i, 0] + w[i, 1] + w[i, 2]):
            bad = i
    blkmax[b] = most
    blkbad[b] = bad


@njit(cache=True, nogil=True, parallel=True, error_model="numpy")
def _kick_drift_par(x, v, w, f, t, xref, blkmax, blkbad, params):
    for b in prange(blkmax.shape[0]):
        _kick_drift_block(np.int64(b), x, v, w, f, t, xref, blkmax, blkbad, params)


@njit(cache=True, nogil=True, error_model="numpy")
def kick_drift(x, v, w, f, t, xref, blkmax, blkbad, params):
    """Half kick v += dt F/(2m), omega += dt T/(2I); drift x += dt v (the rotation of each grain
    by omega dt is applied to its contact pointers in the pair loop).

    Returns the largest squared displacement since the last neighbour-list build [m^2] and
    the first grain whose position or velocity is not finite (-1 if none).
    """
    if _parallel(x.shape[0], params):
        _kick_drift_par(x, v, w, f, t, xref, blkmax, blkbad, params)
    else:
        for b in range(blkmax.shape[0]):
            _kick_drift_block(b, x, v, w, f, t, xref, blkmax, blkbad, params)
    most = 0.0
    bad = -1
    for b in range(blkmax.shape[0]):
        if blkmax[b] > most:
            most = blkmax[b]
        if bad < 0 and blkbad[b] >= 0:
            bad = blkbad[b]
    return most, bad


# ============================================================================ pair forces
@njit(cache=True, nogil=True, error_model="numpy")
def _vsync(v, f, g, h):
    """Velocity at the previous force evaluation: v_k = v_(k+1/2) - h F_k (h = dt/2m)."""
    return (v[g, 0] - h * f[g, 0], v[g, 1] - h * f[g, 1], v[g, 2] - h * f[g, 2])


@njit(cache=True, nogil=True, error_model="numpy")
def _kick_work(p, i, j, v, w, f, t, contact_state, half_kick_v, half_kick_w, weight):
    """Sum over the pair's grains of F_pair . (2 u - weight h F_grain), u the current (half-step
    or synchronised) velocities, h = dt/(2m) (dt/(2I) for torques); times dt/4 this is the exact
    kinetic-energy change caused by the contact's conservative force in one half kick (see
    README, "exact bookkeeping"). weight = 1 gives the half kick just applied, 3 the one
    before it (v_(k-1/2) = v_(k+1/2) - 2 h F_k)."""
    fi = _vec(contact_state, p, C_F)
    if DAMPING:
        fi = (fi[0] - contact_state[p, C_FD], fi[1] - contact_state[p, C_FD + 1],
              fi[2] - contact_state[p, C_FD + 2])
        if HISTORY:
            fi = (fi[0] + contact_state[p, C_FT], fi[1] + contact_state[p, C_FT + 1],
                  fi[2] + contact_state[p, C_FT + 2])
    s = 0.0
    for d in range(3):
        s += fi[d] * ((2.0 * v[i, d] - weight * half_kick_v * f[i, d])
                      - (2.0 * v[j, d] - weight * half_kick_v * f[j, d]))
    if TORQUES:
        for d in range(3):
            tid = contact_state[p, C_TI + d]
            tjd = contact_state[p, C_TJ + d]
            if DAMPING and HISTORY:
                tid -= contact_state[p, C_TT + d]
                tjd -= contact_state[p, C_TT + d]
            s += tid * (2.0 * w[i, d] - weight * half_kick_w * t[i, d])
            s += tjd * (2.0 * w[j, d] - weight * half_kick_w * t[j, d])
    return s


@njit(cache=True, nogil=True, error_model="numpy")
def _zero_forces(p, contact_state):
    for c in range(C_F, C_F + 3):
        contact_state[p, c] = 0.0
    if TORQUES:
        for c in range(3):
            contact_state[p, C_TI + c] = 0.0
            contact_state[p, C_TJ + c] = 0.0
    if DAMPING:
        for c in range(3):
            contact_state[p, C_FD + c] = 0.0
        if HISTORY:
            for c in range(3):
                contact_state[p, C_FT + c] = 0.0
                contact_state[p, C_TT + c] = 0.0


@njit(cache=True, nogil=True, error_model="numpy")
def _previous_energy(p, i, j, x, v, contact_state, params):
    """Stored energy of contact p at the previous evaluation; positions are recovered exactly
    (to round-off) as x - dt v_(k+1/2), pointers and twist are still the stored ones."""
    dt = params[P_DT]
    dx = (x[j, 0] - dt * v[j, 0]) - (x[i, 0] - dt * v[i, 0])
    dy = (x[j, 1] - dt * v[j, 1]) - (x[i, 1] - dt * v[i, 1])
    dz = (x[j, 2] - dt * v[j, 2]) - (x[i, 2] - dt * v[i, 2])
    dist = math.sqrt(dx * dx + dy * dy + dz * dz)
    nc = (dx / dist, dy / dist, dz / dist)
    delta = 2.0 * params[P_RADIUS] - dist
    e = _normal_energy(delta, params)
    if POINTERS:
        e += _sr_energy(_vec(contact_state, p, C_N1), _vec(contact_state, p, C_N2), nc, params)
    if TWISTING:
        e += 0.5 * params[P_KT] * contact_state[p, C_PHI] * contact_state[p, C_PHI]
    if HISTORY:
        if delta > 0.0:
            xi = _vec(contact_state, p, C_XI)
            e += 0.5 * 8.0 * params[P_GSTAR] * math.sqrt(params[P_RED_R] * delta) * dot(xi, xi)
    return e


# The contact loop body is split into the helpers below. The hot ones (``inline="always"``)
# are inlined into ``_pair_block`` at numba-IR level after numba has pruned their disabled
# ``if FLAG:`` branches, so they compile no code for disabled effects and cost no calls. They
# take and return only scalars and tuples (the loop reads and writes the tables): an array
# passed into an inlined function is a new reference, and its reference counting would cost
# more than the contact law itself. Each helper keeps the arithmetic of the loop body it
# replaces term by term, so results are bit-for-bit those of a single loop body.
PairConstants = namedtuple("PairConstants", (
    "radius", "red_radius", "red_mass", "dt", "half_kick_v", "e_star", "g_star", "beta", "eta",
    "f_c", "delta_0", "k_slide", "k_roll", "k_twist", "xi_slide2", "xi_roll2", "phi_crit", "mu"))


@njit(cache=True, nogil=True, error_model="numpy")
def _pair_constants(params):
    """The contact-law constants of the parameter vector, by name (see params.py)."""
    dt = params[P_DT]
    return PairConstants(params[P_RADIUS], params[P_RED_R], params[P_RED_M], dt,
                         0.5 * dt / params[P_MASS], params[P_ESTAR], params[P_GSTAR],
                         params[P_BETA], params[P_ETA], params[P_FC], params[P_DELTA0],
                         params[P_KS], params[P_KR], params[P_KT], params[P_XIS2],
                         params[P_XIR2], params[P_PHIC], params[P_MU])


@njit(cache=True, nogil=True, error_model="numpy")
def _book_dashpot_work(p, i, j, v, w, f, t, contact_state, params):
    """Book the work dt f_d . v_k of the dashpot forces of the previous evaluation k: they
    acted in two half kicks (v holds v_(k+1/2), f holds F_k)."""
    dt = params[P_DT]
    half_kick_v = 0.5 * dt / params[P_MASS]
    half_kick_w = 0.5 * dt / params[P_INERTIA]
    vi = _vsync(v, f, i, half_kick_v)
    vj = _vsync(v, f, j, half_kick_v)
    contact_state[p, C_DD] -= dt * (contact_state[p, C_FD] * (vi[0] - vj[0])
                                    + contact_state[p, C_FD + 1] * (vi[1] - vj[1])
                                    + contact_state[p, C_FD + 2] * (vi[2] - vj[2]))
    if HISTORY:
        # tangential dashpot: force f on j, torque T on both grains
        wk = 0.0
        for d in range(3):
            wk += contact_state[p, C_FT + d] * (vj[d] - vi[d])
            wk += contact_state[p, C_TT + d] * ((w[i, d] - half_kick_w * t[i, d])
                                                + (w[j, d] - half_kick_w * t[j, d]))
        contact_state[p, C_DD] -= dt * wk


@njit(cache=True, nogil=True, error_model="numpy")
def _book_breaking(p, i, j, x, v, w, f, t, contact_state, params):
    """Eq. 10: a breaking contact dissipates everything it stored. Booked as the stored energy
    at the last evaluation minus the kinetic work of its last half kick
    (dt/4) f . (v_k + v_(k+1/2)), which closes the energy total exactly; clears its forces."""
    dt = params[P_DT]
    half_kick_v = 0.5 * dt / params[P_MASS]
    half_kick_w = 0.5 * dt / params[P_INERTIA]
    e = _previous_energy(p, i, j, x, v, contact_state, params)
    contact_state[p, C_EBRK] += e - 0.25 * dt * _kick_work(p, i, j, v, w, f, t, contact_state,
                                                           half_kick_v, half_kick_w, 1.0)
    _zero_forces(p, contact_state)


@njit(inline="always", nogil=True, error_model="numpy")
def _is_broken(delta, delta_0, delta_c):
    """Whether a contact at compression delta [m] breaks: Hertz at delta <= 0; JKR beyond the
    stable branch's end -delta_c (Wada et al. 2007, pull-off under displacement control) or,
    with BREAK_LOAD, beyond the maximum tensile force at -delta_p = -4^(-2/3) delta_0 (pull-off
    under load control, a = a0/4^(1/3), F = -F_c; contact_jkr.py)."""
    if HERTZ:
        return delta <= 0.0
    if BREAK_LOAD:
        return delta < -D_PULL * delta_0
    return delta < -delta_c


@njit(inline="always", nogil=True, error_model="numpy")
def _rotated_pointers(n1, n2, wi, wj, dt):
    """Contact pointers n1 (on i) and n2 (on j) turned with their grains by the exact rotation
    of the drift, omega_g dt (omega is constant during the drift)."""
    return (renormalized(rotate_vector(n1, wi[0] * dt, wi[1] * dt, wi[2] * dt)),
            renormalized(rotate_vector(n2, wj[0] * dt, wj[1] * dt, wj[2] * dt)))


@njit(inline="always", nogil=True, error_model="numpy")
def _advanced_twist(phi, vi, vj, wi, wj, nc, inv_dist, dt):
    """Twist angle [rad] after the drift: phi + dt (omega_i - omega_j) . n_mid with the normal
    at the middle of the drift, n_mid = n_c - dt/(2d) (I - n_c n_c) v_rel + O(dt^2) (the
    normal moved by dt (I - n_c n_c) v_rel / d; second order like the rest of the step, no
    sqrt needed)."""
    rvx = vj[0] - vi[0]
    rvy = vj[1] - vi[1]
    rvz = vj[2] - vi[2]
    rvn = rvx * nc[0] + rvy * nc[1] + rvz * nc[2]
    hd = 0.5 * dt * inv_dist
    mx = nc[0] - hd * (rvx - rvn * nc[0])
    my = nc[1] - hd * (rvy - rvn * nc[1])
    mz = nc[2] - hd * (rvz - rvn * nc[2])
    return phi + dt * ((wi[0] - wj[0]) * mx + (wi[1] - wj[1]) * my + (wi[2] - wj[2]) * mz)


@njit(inline="always", nogil=True, error_model="numpy")
def _normal_dashpot(vi, vj, fi, fj, nc, delta, stepping, c):
    """Normal dashpot force f_dn = eta v_n [N] (on i along +n_c; subtracted from the normal
    force).

    v_n is the normal velocity at the time of the force, v_(k+1) ~ v_(k+1/2) + dt F_k/(2m):
    using the half-step velocity itself (as LAMMPS/LIGGGHTS do) lags by dt/2 and biases the
    restitution by O(dt) (-3 % for e = 0.2 at dt = tau/50). The bookkeeping books the work of
    whatever force was applied, so it stays exact either way. Hertz: LIGGGHTS' eta =
    -2 sqrt(5/6) beta sqrt(S_n m*), S_n = 2 E* sqrt(R delta); JKR: the constant eta.
    """
    if stepping:
        h = c.half_kick_v
        vn = 0.0
        vn += ((vj[0] + h * fj[0]) - (vi[0] + h * fi[0])) * nc[0]
        vn += ((vj[1] + h * fj[1]) - (vi[1] + h * fi[1])) * nc[1]
        vn += ((vj[2] + h * fj[2]) - (vi[2] + h * fi[2])) * nc[2]
    else:
        vn = (vj[0] - vi[0]) * nc[0] + (vj[1] - vi[1]) * nc[1] + (vj[2] - vi[2]) * nc[2]
    if HERTZ:
        s_n = 2.0 * c.e_star * math.sqrt(c.red_radius * delta)
        eta = -2.0 * SQRT_5_6 * c.beta * math.sqrt(s_n * c.red_mass)
    else:
        eta = c.eta
    return eta * vn


@njit(inline="always", nogil=True, error_model="numpy")
def _limit_sliding(n1, n2, nc, c):
    """Pointers moved back to the sliding limit if the drift carried the sliding spring beyond
    it, and the energy the plastic step dissipated [J] (0 if none).

    Verlet applies the force at the limit at both ends of the step, so the kinetic energy it
    removed is k d_c (|d| - d_c) (the work against the capped force), which is what is booked
    (Seizinger's form). Booking (k/2)(|d|^2 - d_c^2) instead would count (k/2)(v dt)^2 too much
    in every plastic step, an O(dt) drift of the total. The small change the correction makes
    in the rolling spring is booked exactly.
    """
    z, _wn = sliding_displacement(n1, n2, nc, c.radius)
    z2 = dot(z, z)
    booked = 0.0
    if z2 > c.xi_slide2:
        zc = math.sqrt(c.xi_slide2)
        zm = math.sqrt(z2)
        e_other = 0.0
        if ROLLING:
            q = rolling_displacement(n1, n2, c.red_radius)
            e_other = 0.5 * c.k_roll * dot(q, q)
        n1, n2 = slide_correct(n1, n2, nc, zc / zm)
        if ROLLING:
            q = rolling_displacement(n1, n2, c.red_radius)
            e_other -= 0.5 * c.k_roll * dot(q, q)
        booked = c.k_slide * zc * (zm - zc) + e_other
    return n1, n2, booked


@njit(inline="always", nogil=True, error_model="numpy")
def _limit_rolling(n1, n2, nc, c):
    """The rolling counterpart of :func:`_limit_sliding` (same plastic-step booking)."""
    xi = rolling_displacement(n1, n2, c.red_radius)
    x2 = dot(xi, xi)
    booked = 0.0
    if x2 > c.xi_roll2:
        xc = math.sqrt(c.xi_roll2)
        xm = math.sqrt(x2)
        e_other = 0.0
        if SLIDING:
            q, _wn = sliding_displacement(n1, n2, nc, c.radius)
            e_other = 0.5 * c.k_slide * dot(q, q)
        n1, n2 = roll_correct(n1, n2, xc / xm)
        if SLIDING:
            q, _wn = sliding_displacement(n1, n2, nc, c.radius)
            e_other -= 0.5 * c.k_slide * dot(q, q)
        booked = c.k_roll * xc * (xm - xc) + e_other
    return n1, n2, booked


@njit(inline="always", nogil=True, error_model="numpy")
def _pointer_springs(n1, n2, nc, dist, fj, ti, tj, c):
    """Wada et al. (2007) rolling and sliding springs of a JKR contact: the pointers corrected
    at the springs' limits, their force on j and torques on i and j added to (fj, ti, tj), and
    the energies the sliding and rolling plastic steps dissipated [J]. With only one of the two
    springs enabled the pointers are re-anchored every step (free rolling / free sliding)."""
    slid = 0.0
    rolled = 0.0
    if SLIDING and not ROLLING:
        n1, n2 = reanchor_free_rolling(n1, n2, nc)
    if ROLLING and not SLIDING:
        n1, n2 = reanchor_free_sliding(n1, n2, nc)
    if SLIDING:
        n1, n2, slid = _limit_sliding(n1, n2, nc, c)
    if ROLLING:
        n1, n2, rolled = _limit_rolling(n1, n2, nc, c)
        xi = rolling_displacement(n1, n2, c.red_radius)
        a, c_ = rolling_torques(n1, n2, xi, c.red_radius, c.k_roll)
        ti = (ti[0] + a[0], ti[1] + a[1], ti[2] + a[2])
        tj = (tj[0] + c_[0], tj[1] + c_[1], tj[2] + c_[2])
    if SLIDING:
        z, wn = sliding_displacement(n1, n2, nc, c.radius)
        fs, a, c_ = sliding_force_torques(n1, n2, z, wn, dist, c.radius, c.k_slide)
        fj = (fj[0] + fs[0], fj[1] + fs[1], fj[2] + fs[2])
        ti = (ti[0] + a[0], ti[1] + a[1], ti[2] + a[2])
        tj = (tj[0] + c_[0], tj[1] + c_[1], tj[2] + c_[2])
    return n1, n2, fj, ti, tj, slid, rolled


@njit(inline="always", nogil=True, error_model="numpy")
def _twisting_spring(phi, nc, ti, tj, c):
    """Twisting spring: phi held to its limit, its torques -/+ k_t phi n_c on i/j added to
    (ti, tj), and the energy the plastic step dissipated [J] (booked as for the pointer
    springs; 0 if none)."""
    booked = 0.0
    phic = c.phi_crit
    if phi > phic or phi < -phic:
        lim = phic if phi > 0.0 else -phic
        booked = c.k_twist * phic * (abs(phi) - phic)
        phi = lim
    kp = c.k_twist * phi
    ti = (ti[0] - kp * nc[0], ti[1] - kp * nc[1], ti[2] - kp * nc[2])
    tj = (tj[0] + kp * nc[0], tj[1] + kp * nc[1], tj[2] + kp * nc[2])
    return phi, ti, tj, booked


@njit(inline="always", nogil=True, error_model="numpy")
def _contact_point_velocity(vi, vj, wi, wj, nc, r):
    """Tangential velocity of j's contact point relative to i's [m/s]:
    v_j - v_i - r (w_i + w_j) x n_c, less its normal part."""
    wsum = (wi[0] + wj[0], wi[1] + wj[1], wi[2] + wj[2])
    rc = cross(wsum, nc)
    vc = (vj[0] - vi[0] - r * rc[0], vj[1] - vi[1] - r * rc[1], vj[2] - vi[2] - r * rc[2])
    vcn = dot(vc, nc)
    return (vc[0] - vcn * nc[0], vc[1] - vcn * nc[1], vc[2] - vcn * nc[2])


@njit(inline="always", nogil=True, error_model="numpy")
def _transported_history(xi, vi, vj, nc, sep, kt, vt, advance_state, c):
    """The history displacement xi [m] carried into the current tangent plane (its length
    kept) and, during a step, advanced by v_t dt; with the spring energy it lost without work
    [J] (0 if none).

    k_t = 8 G* sqrt(R delta) follows the compression, so the spring energy changes by
    |xi|^2 (k_t,new - k_t,old)/2 without any work (the history spring is not a potential;
    LIGGGHTS has the same model); that change is booked in the sliding channel, with the
    compression of the previous evaluation recovered from x - dt v.
    """
    dt = c.dt
    lost = 0.0
    m0 = dot(xi, xi)
    if advance_state and m0 > 0.0:
        ox = sep[0] - dt * (vj[0] - vi[0])
        oy = sep[1] - dt * (vj[1] - vi[1])
        oz = sep[2] - dt * (vj[2] - vi[2])
        d_old = 2.0 * c.radius - math.sqrt(ox * ox + oy * oy + oz * oz)
        kt_old = 8.0 * c.g_star * math.sqrt(c.red_radius * max(d_old, 0.0))
        lost = 0.5 * m0 * (kt - kt_old)
    if m0 > 0.0:
        xn = dot(xi, nc)
        xi = (xi[0] - xn * nc[0], xi[1] - xn * nc[1], xi[2] - xn * nc[2])
        m1 = dot(xi, xi)
        if m1 > 0.0:
            sc = math.sqrt(m0 / m1)
            xi = (xi[0] * sc, xi[1] * sc, xi[2] * sc)
    if advance_state:
        xi = (xi[0] + vt[0] * dt, xi[1] + vt[1] * dt, xi[2] + vt[2] * dt)
    return xi, lost


@njit(inline="always", nogil=True, error_model="numpy")
def _history_spring(xi, vi, vj, wi, wj, nc, delta, sep, fn, advance_state, fj, ti, tj, c):
    """Hertz tangential history spring with Coulomb limit (LIGGGHTS-like): the new history xi,
    its dashpot force ftd on j, (fj, ti, tj) with its force and torques added, and the energies
    booked in the sliding channel (lost as k_t follows delta; the Coulomb cut-back).

    As LIGGGHTS' tangential_model_history, the spring alone is held to the Coulomb limit
    (eq. 3) and a sliding contact has no tangential dashpot. (Capping spring plus dashpot, as
    LAMMPS' gran/hertz/history does, re-sets the spring to -(F_cap + gamma_t v_t)/k_t, which
    can store more energy than before without any work: in a settling pile that put 25 % of
    the dissipated energy out of balance.) The cut-back is booked as the work against the
    capped spring force (as for the JKR springs); the dashpot's work one step later.
    """
    r = c.radius
    vt = _contact_point_velocity(vi, vj, wi, wj, nc, r)
    kt = 8.0 * c.g_star * math.sqrt(c.red_radius * delta)
    xi, lost = _transported_history(xi, vi, vj, nc, sep, kt, vt, advance_state, c)
    fmax = c.mu * abs(fn)
    m_before = math.sqrt(dot(xi, xi))
    ftd = (0.0, 0.0, 0.0)
    cut = 0.0
    if kt * m_before > fmax:
        sc = fmax / (kt * m_before)
        xi = (xi[0] * sc, xi[1] * sc, xi[2] * sc)
        m_after = math.sqrt(dot(xi, xi))
        cut = kt * m_after * (m_before - m_after)
    elif DAMPING:
        gt = -2.0 * SQRT_5_6 * c.beta * math.sqrt(kt * c.red_mass)
        ftd = (-gt * vt[0], -gt * vt[1], -gt * vt[2])
    ft = (-kt * xi[0] + ftd[0], -kt * xi[1] + ftd[1], -kt * xi[2] + ftd[2])
    fj = (fj[0] + ft[0], fj[1] + ft[1], fj[2] + ft[2])
    tq = cross(nc, ft)
    ti = (ti[0] - r * tq[0], ti[1] - r * tq[1], ti[2] - r * tq[2])
    tj = (tj[0] - r * tq[0], tj[1] - r * tq[1], tj[2] - r * tq[2])
    return xi, ftd, fj, ti, tj, lost, cut


# fastmath "contract" only: lets LLVM fuse a * b + c into one FMA instruction (one rounding
# instead of two; deterministic, and NaN/inf still propagate and are caught: no "nnan"/"ninf")
@njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _pair_block(b, npair, x, v, w, f, t, contact_pairs, contact_state, pf, params, stepping,
                pair_status):
    """Evaluate the contacts of block b: forces, torques, state and energy bookkeeping.

    ``stepping``: inside a time step (v holds v_(k+1/2), f holds F_k; pointers rotate and the
    bookkeeping runs) or a static evaluation. Writes (number broken, first contact compressed
    beyond max_overlap or -1) into ``pair_status[b]``. Stores per contact the force on i (j
    gets the opposite), the torques on i and j, and the contact's state.
    """
    c = _pair_constants(params)
    lo = b * BLOCK
    hi = min(npair, lo + BLOCK)
    dt = c.dt
    half_kick_w = 0.5 * dt / params[P_INERTIA]
    nbroken = 0
    first_overlap = -1
    for p in range(lo, hi):
        i = contact_pairs[p, 0]
        j = contact_pairs[p, 1]
        sep = (x[j, 0] - x[i, 0], x[j, 1] - x[i, 1], x[j, 2] - x[i, 2])
        dist = math.sqrt(sep[0] * sep[0] + sep[1] * sep[1] + sep[2] * sep[2])
        inv = 1.0 / dist
        nc = (sep[0] * inv, sep[1] * inv, sep[2] * inv)
        delta = 2.0 * c.radius - dist
        flag = contact_pairs[p, 2] if stepping else FLAG_LIVE
        if stepping:
            if DAMPING:
                _book_dashpot_work(p, i, j, v, w, f, t, contact_state, params)
            if flag == FLAG_FRESH:
                # kinetic work of the formation step's half kick, (dt/4) f.(v_(k-1/2) + v_k)
                contact_state[p, C_DF] -= 0.25 * dt * _kick_work(
                    p, i, j, v, w, f, t, contact_state, c.half_kick_v, half_kick_w, 3.0)
        broken = _is_broken(delta, c.delta_0, params[P_DELTAC])
        if broken:
            _book_breaking(p, i, j, x, v, w, f, t, contact_state, params)
            contact_pairs[p, 2] = FLAG_BROKEN
            nbroken += 1
            continue
        if delta > params[P_MAX_OVERLAP] and first_overlap < 0:
            first_overlap = p
        advance_state = stepping and flag != FLAG_NEW
        vi = _vec(v, i, 0)
        vj = _vec(v, j, 0)
        wi = _vec(w, i, 0)
        wj = _vec(w, j, 0)
        n1 = (0.0, 0.0, 0.0)
        n2 = (0.0, 0.0, 0.0)
        if POINTERS:
            n1 = _vec(contact_state, p, C_N1)
            n2 = _vec(contact_state, p, C_N2)
            if advance_state:
                n1, n2 = _rotated_pointers(n1, n2, wi, wj, dt)
        phi = 0.0
        if TWISTING:
            phi = contact_state[p, C_PHI]
            if advance_state:
                phi = _advanced_twist(phi, vi, vj, wi, wj, nc, inv, dt)
        # normal force (eq. 6 JKR, warm-started from the last root; eq. 4 Hertz), repulsive > 0
        if HERTZ:
            fn = hertz_force(delta, c.e_star, c.red_radius)
        else:
            y = jkr_y_warm(delta / c.delta_0, contact_state[p, C_Y])
            contact_state[p, C_Y] = y
            fn = jkr_force_y(y, c.f_c)
        if DAMPING:
            fdn = _normal_dashpot(vi, vj, _vec(f, i, 0), _vec(f, j, 0), nc, delta, stepping, c)
            fn -= fdn
            # damping force on i, kept for the exact work bookkeeping
            _put(contact_state, p, C_FD, (fdn * nc[0], fdn * nc[1], fdn * nc[2]))
        fj = (fn * nc[0], fn * nc[1], fn * nc[2])
        ti = (0.0, 0.0, 0.0)
        tj = (0.0, 0.0, 0.0)
        if POINTERS:
            n1, n2, fj, ti, tj, slid, rolled = _pointer_springs(n1, n2, nc, dist, fj, ti, tj, c)
            if SLIDING:
                contact_state[p, C_DS] += slid
            if ROLLING:
                contact_state[p, C_DR] += rolled
            _put(contact_state, p, C_N1, n1)
            _put(contact_state, p, C_N2, n2)
        if TWISTING:
            phi, ti, tj, twisted = _twisting_spring(phi, nc, ti, tj, c)
            contact_state[p, C_DT] += twisted
            contact_state[p, C_PHI] = phi
        if HISTORY:
            xi, ftd, fj, ti, tj, lost, cut = _history_spring(
                _vec(contact_state, p, C_XI), vi, vj, wi, wj, nc, delta, sep, fn, advance_state,
                fj, ti, tj, c)
            contact_state[p, C_DS] -= lost
            contact_state[p, C_DS] += cut
            if DAMPING:
                # its work is booked one step later (as the normal dashpot's)
                _put(contact_state, p, C_FT, ftd)
                q = cross(nc, ftd)
                _put(contact_state, p, C_TT, (-c.radius * q[0], -c.radius * q[1],
                                              -c.radius * q[2]))
            _put(contact_state, p, C_XI, xi)
        contact_state[p, C_F] = -fj[0]
        contact_state[p, C_F + 1] = -fj[1]
        contact_state[p, C_F + 2] = -fj[2]
        pf[p, 0] = -fj[0]
        pf[p, 1] = -fj[1]
        pf[p, 2] = -fj[2]
        if TORQUES:
            _put(contact_state, p, C_TI, ti)
            _put(contact_state, p, C_TJ, tj)
            _put(pf, p, 3, ti)
            _put(pf, p, 6, tj)
        if flag == FLAG_NEW and stepping:
            # discrete-time formation: the contact is first seen at delta >= 0, not at 0
            contact_state[p, C_DF] -= _normal_energy(delta, params)
            contact_pairs[p, 2] = FLAG_FRESH
        else:
            contact_pairs[p, 2] = FLAG_LIVE
    pair_status[b, 0] = nbroken
    pair_status[b, 1] = first_overlap


@njit(cache=True, nogil=True, parallel=True, error_model="numpy")
def _pair_par(nb, npair, x, v, w, f, t, contact_pairs, contact_state, pf, params, stepping,
              pair_status):
    for b in prange(nb):
        _pair_block(np.int64(b), npair, x, v, w, f, t, contact_pairs, contact_state, pf, params,
                    stepping, pair_status)


@njit(cache=True, nogil=True, error_model="numpy")
def pair_forces(npair, x, v, w, f, t, contact_pairs, contact_state, pf, params, stepping,
                pair_status):
    """Evaluate all contacts; return (number broken, first over-compressed contact or -1).

    Besides the contact table, each contact's force on i and torques on i and j go to row p
    of ``pf`` (PF_COLS columns), a compact copy that only lives through the step: the grain
    sums read 72 contiguous bytes per contact there instead of the three column groups of
    the table's wide row (two cache lines of 176 bytes), which cut their time by ~1/4 at
    2 x 32,000 grains (benchmarks/profile_jkr.py). The values are the same, so are the sums.

    ``stepping`` is True inside a time step (pointers rotate, bookkeeping runs) and False for a
    static evaluation of the current state."""
    nb = _nblocks(npair)
    if _parallel(npair, params):
        _pair_par(nb, npair, x, v, w, f, t, contact_pairs, contact_state, pf, params, stepping,
                  pair_status)
    else:
        for b in range(nb):
            _pair_block(b, npair, x, v, w, f, t, contact_pairs, contact_state, pf, params, stepping,
                        pair_status)
    nbroken = 0
    ovl = -1
    for b in range(nb):
        nbroken += pair_status[b, 0]
        if ovl < 0 and pair_status[b, 1] >= 0:
            ovl = pair_status[b, 1]
    return nbroken, ovl


# ============================================================================ plane walls
@njit(cache=True, nogil=True, error_model="numpy")
def _wall_tangential(i, c0, nrm, delta, fn, x, v, w, f, t, params, kick, wall_state, wall_table,
                     k):
    """Tangential force and torque of wall ``wall_table[k]`` on grain i (LIGGGHTS' history
    model, see walls.py); updates the wall state block ``c0`` of grain i and books its energies:
    the k_t change (the history spring is not a potential), the Coulomb cut-back and, at
    separation, the spring energy left (the stored energy at the last evaluation minus the
    work of its last half kick, as for a pair breaking)."""
    r = params[P_RADIUS]
    dt = params[P_DT]
    half_kick_v = 0.5 * dt / params[P_MASS]
    half_kick_w = 0.5 * dt / params[P_INERTIA]
    was_in = wall_state[i, c0 + WS_IN] > 0.0
    if delta <= 0.0 and not was_in:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    a = int(wall_table[k, W_AXIS])
    side = wall_table[k, W_SIDE]
    xi = (wall_state[i, c0 + WS_XI], wall_state[i, c0 + WS_XI + 1], wall_state[i, c0 + WS_XI + 2])
    kt_old = 0.0
    if kick and was_in:
        # compression of the previous evaluation, recovered from x - dt v_(k+1/2)
        d_old = r - side * (x[i, a] - dt * v[i, a] - wall_table[k, W_POS])
        kt_old = 8.0 * wall_table[k, W_GSTAR] * math.sqrt(r * max(d_old, 0.0))
    if delta <= 0.0:
        if kick and was_in:
            fs = (-kt_old * xi[0], -kt_old * xi[1], -kt_old * xi[2])
            q = cross(nrm, fs)
            kw = 0.0
            for d in range(3):
                kw += fs[d] * (2.0 * v[i, d] - half_kick_v * f[i, d])
                kw += -r * q[d] * (2.0 * w[i, d] - half_kick_w * t[i, d])
            wall_state[i, c0 + WS_EB] += 0.5 * kt_old * dot(xi, xi) - 0.25 * dt * kw
        for d in range(3):
            wall_state[i, c0 + WS_XI + d] = 0.0
            wall_state[i, c0 + WS_FT + d] = 0.0
            wall_state[i, c0 + WS_TT + d] = 0.0
        wall_state[i, c0 + WS_IN] = 0.0
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    # velocity of the grain's contact point (x - r n) relative to the wall, tangential part
    vv = (v[i, 0], v[i, 1], v[i, 2])
    wxn = cross((w[i, 0], w[i, 1], w[i, 2]), nrm)
    vn = dot(vv, nrm)
    vt = (vv[0] - vn * nrm[0] - r * wxn[0], vv[1] - vn * nrm[1] - r * wxn[1],
          vv[2] - vn * nrm[2] - r * wxn[2])
    kt = 8.0 * wall_table[k, W_GSTAR] * math.sqrt(r * delta)
    xi_old = xi
    advance = kick and was_in
    if advance:
        # the plane does not turn: xi stays in it (v_t is tangential)
        xi = (xi[0] + vt[0] * dt, xi[1] + vt[1] * dt, xi[2] + vt[2] * dt)
    xi_adv = xi
    ftd = (0.0, 0.0, 0.0)
    fmax = wall_table[k, W_MU] * abs(fn)
    m_before = math.sqrt(dot(xi, xi))
    if kt * m_before > fmax:
        # sliding: the spring is cut back to the Coulomb limit (eq. 3), no dashpot (LIGGGHTS)
        sc = fmax / (kt * m_before)
        xi = (xi[0] * sc, xi[1] * sc, xi[2] * sc)
    elif DAMPING:
        gt = -2.0 * SQRT_5_6 * wall_table[k, W_BETA] * math.sqrt(kt * params[P_MASS])
        ftd = (-gt * vt[0], -gt * vt[1], -gt * vt[2])
    if advance:
        # The spring's energy balance over the drift: the kinetic work of its force (the
        # trapezoid of the two half kicks, -(k_o xi_o + k xi) . (xi_adv - xi_o)/2) plus the
        # change of 0.5 k |xi|^2 is what the step dissipated: the Coulomb cut-back and the work
        # k_t does not do while it follows delta (the history spring is not a potential;
        # booking only 0.5 |xi_o|^2 (k - k_o) leaves an O(dt) error per impact)
        d_ = 0.0
        for d in range(3):
            d_ += 0.5 * (kt_old * xi_old[d] + kt * xi[d]) * (xi_adv[d] - xi_old[d])
        d_ += 0.5 * kt_old * dot(xi_old, xi_old) - 0.5 * kt * dot(xi, xi)
        wall_state[i, c0 + WS_DS] += d_
    ft = (-kt * xi[0] + ftd[0], -kt * xi[1] + ftd[1], -kt * xi[2] + ftd[2])
    q = cross(nrm, ft)
    tq = (-r * q[0], -r * q[1], -r * q[2])
    qd = cross(nrm, ftd)
    for d in range(3):
        wall_state[i, c0 + WS_XI + d] = xi[d]
        wall_state[i, c0 + WS_FT + d] = ftd[d]
        wall_state[i, c0 + WS_TT + d] = -r * qd[d]
    wall_state[i, c0 + WS_IN] = 1.0
    return ft, tq


@njit(cache=True, nogil=True, error_model="numpy")
def _wall_force(i, x, v, w, f, t, params, kick, wall_state, wall_table):
    """Force and torque of all plane walls (rows of ``wall_table``, see walls.py) on grain i, as
    ((fx, fy, fz), (tx, ty, tz)).

    Each wall is a flat body of infinite radius and mass: R = r, m* = m. Its elastic energy
    U = (8/15) E* sqrt(r) delta^(5/2) is a function of the position (booked in energies()); its
    dashpots (LIGGGHTS form, as for grain pairs) are booked like the pair dashpots: the wall
    state keeps the damping forces of the last evaluation, whose work dt f_d . v_k is booked at
    the next evaluation. Called with f[i], t[i] still holding F_k, T_k and v[i], w[i] the
    half-step velocities when ``kick``.
    """
    r = params[P_RADIUS]
    dt = params[P_DT]
    half_kick_v = 0.5 * dt / params[P_MASS]
    half_kick_w = 0.5 * dt / params[P_INERTIA]
    fx = 0.0
    fy = 0.0
    fz = 0.0
    tx = 0.0
    ty = 0.0
    tz = 0.0
    for k in range(wall_table.shape[0]):
        c0 = k * WC
        a = int(wall_table[k, W_AXIS])
        side = wall_table[k, W_SIDE]
        nrm = (side if a == 0 else 0.0, side if a == 1 else 0.0, side if a == 2 else 0.0)
        delta = r - side * (x[i, a] - wall_table[k, W_POS])
        in_before = wall_state[i, c0 + WS_FD] != 0.0
        if WALL_FRICTION:
            in_before = in_before or wall_state[i, c0 + WS_IN] > 0.0
        if DAMPING and kick and in_before:
            # the damping forces of evaluation k acted in two half kicks: work dt f_d . v_k
            wkd = wall_state[i, c0 + WS_FD] * side * (v[i, a] - half_kick_v * f[i, a])
            if WALL_FRICTION:
                for d in range(3):
                    wkd += wall_state[i, c0 + WS_FT + d] * (v[i, d] - half_kick_v * f[i, d])
                    wkd += wall_state[i, c0 + WS_TT + d] * (w[i, d] - half_kick_w * t[i, d])
            wall_state[i, c0 + WS_DD] -= dt * wkd
        fn = 0.0
        fdn = 0.0
        if delta > 0.0:
            fn = hertz_force(delta, wall_table[k, W_ESTAR], r)
            if DAMPING:
                # velocity extrapolated to the force time (see the pair dashpot)
                vn = side * (v[i, a] + half_kick_v * f[i, a] if kick else v[i, a])
                s_n = 2.0 * wall_table[k, W_ESTAR] * math.sqrt(r * delta)
                eta = -2.0 * SQRT_5_6 * wall_table[k, W_BETA] * math.sqrt(s_n * params[P_MASS])
                fdn = -eta * vn
                fn += fdn
            fx += fn * nrm[0]
            fy += fn * nrm[1]
            fz += fn * nrm[2]
        if DAMPING:
            wall_state[i, c0 + WS_FD] = fdn
        if WALL_FRICTION and (delta > 0.0 or wall_state[i, c0 + WS_IN] > 0.0):
            # (tested here: a call with this many array arguments costs ~0.1 us in reference
            # counting even when it returns at once)
            ft, tq = _wall_tangential(i, c0, nrm, delta, fn, x, v, w, f, t, params, kick,
                                      wall_state,
                                      wall_table, k)
            fx += ft[0]
            fy += ft[1]
            fz += ft[2]
            tx += tq[0]
            ty += tq[1]
            tz += tq[2]
    return (fx, fy, fz), (tx, ty, tz)


@njit(cache=True, nogil=True, error_model="numpy")
def _wall_pending_damping(i, v, w, f, t, params, wall_state, wall_table):
    """(dt/4) f_d . (v_(k-1/2) + v_k) summed over grain i's wall dashpots: the work of the one
    half kick the last damping forces have acted in so far (v holds v_k, f F_k)."""
    half_kick_v = 0.5 * params[P_DT] / params[P_MASS]
    half_kick_w = 0.5 * params[P_DT] / params[P_INERTIA]
    s_ = 0.0
    for k in range(wall_table.shape[0]):
        c0 = k * WC
        a = int(wall_table[k, W_AXIS])
        s_ += wall_state[i, c0 + WS_FD] * wall_table[k, W_SIDE] * (2.0 * v[i, a]
                                                                   - half_kick_v * f[i, a])
        if WALL_FRICTION:
            for d in range(3):
                s_ += wall_state[i, c0 + WS_FT + d] * (2.0 * v[i, d] - half_kick_v * f[i, d])
                s_ += wall_state[i, c0 + WS_TT + d] * (2.0 * w[i, d] - half_kick_w * t[i, d])
    return 0.25 * params[P_DT] * s_


# ============================================================================ grain sums
@njit(cache=True, nogil=True, error_model="numpy")
def _reduce_block(b, x, v, w, f, t, slots, nslot, contact_pairs, contact_state, pf, params, kick,
                  grain_status, wall_state, wall_table):
    n = x.shape[0]
    lo = b * BLOCK
    hi = min(n, lo + BLOCK)
    m = params[P_MASS]
    half_kick_v = 0.5 * params[P_DT] / m
    half_kick_w = 0.5 * params[P_DT] / params[P_INERTIA]
    bad = -1
    for i in range(lo, hi):
        fx = 0.0
        fy = 0.0
        fz = 0.0
        tx = 0.0
        ty = 0.0
        tz = 0.0
        for k in range(nslot[i]):
            # the side is selected without a branch (i is the contact's first grain in about
            # half of the slots, at random, so a branch is mispredicted half of the time):
            # fx + (-1.0) * F is fx - F exactly, so the sums are bit-for-bit those of the
            # if/else form
            p = slots[i, k]
            first = contact_pairs[p, 0] == i
            sign = 1.0 if first else -1.0
            fx += sign * pf[p, 0]
            fy += sign * pf[p, 1]
            fz += sign * pf[p, 2]
            if TORQUES:
                ct = 3 if first else 6
                tx += pf[p, ct]
                ty += pf[p, ct + 1]
                tz += pf[p, ct + 2]
        if GRAVITY:
            fx += m * params[P_GX]
            fy += m * params[P_GY]
            fz += m * params[P_GZ]
        if WALL:
            wf, wt = _wall_force(i, x, v, w, f, t, params, kick, wall_state, wall_table)
            fx += wf[0]
            fy += wf[1]
            fz += wf[2]
            if TORQUES:
                tx += wt[0]
                ty += wt[1]
                tz += wt[2]
        f[i, 0] = fx
        f[i, 1] = fy
        f[i, 2] = fz
        if TORQUES:
            t[i, 0] = tx
            t[i, 1] = ty
            t[i, 2] = tz
        if kick:
            v[i, 0] += half_kick_v * fx
            v[i, 1] += half_kick_v * fy
            v[i, 2] += half_kick_v * fz
            if TORQUES:
                w[i, 0] += half_kick_w * tx
                w[i, 1] += half_kick_w * ty
                w[i, 2] += half_kick_w * tz
        s = (fx + fy + fz + tx + ty + tz + v[i, 0] + v[i, 1] + v[i, 2] + w[i, 0] + w[i, 1]
             + w[i, 2] + x[i, 0] + x[i, 1] + x[i, 2])
        if bad < 0 and not math.isfinite(s):
            bad = i
    grain_status[b] = bad


@njit(cache=True, nogil=True, parallel=True, error_model="numpy")
def _reduce_par(x, v, w, f, t, slots, nslot, contact_pairs, contact_state, pf, params, kick,
                grain_status, wall_state, wall_table):
    for b in prange(grain_status.shape[0]):
        _reduce_block(np.int64(b), x, v, w, f, t, slots, nslot, contact_pairs, contact_state, pf,
                      params, kick, grain_status, wall_state,
                      wall_table)


@njit(cache=True, nogil=True, error_model="numpy")
def reduce_kick(x, v, w, f, t, slots, nslot, contact_pairs, contact_state, pf, params, kick,
                grain_status, wall_state, wall_table):
    """Sum each grain's contacts (and gravity) into F, T; optionally the closing half kick.

    Returns the first grain index with a non-finite state, or -1.
    """
    if _parallel(x.shape[0], params):
        _reduce_par(x, v, w, f, t, slots, nslot, contact_pairs, contact_state, pf, params, kick,
                    grain_status, wall_state, wall_table)
    else:
        for b in range(grain_status.shape[0]):
            _reduce_block(b, x, v, w, f, t, slots, nslot, contact_pairs, contact_state, pf, params,
                          kick, grain_status, wall_state, wall_table)
    for b in range(grain_status.shape[0]):
        if grain_status[b] >= 0:
            return grain_status[b]
    return -1


# ============================================================================ contact tables
# Contact marks. A neighbour-list entry nbr[i, q] = j of a pair that is a live contact is
# stored as ~j (= -j - 1 < 0), so the detection of new contacts skips it with a sign test
# instead of searching i's contact slots: nearly every touching neighbour pair is a contact,
# so the search was most of the detection's cost. Marks are set when a contact is made,
# cleared when it breaks, and rebuilt from the contact table after every neighbour-list build
# and at the start of every call (so a list built elsewhere is marked too). The contacts made
# and their order are exactly those of the search.
@njit(cache=True, nogil=True, error_model="numpy")
def _set_mark(i, j, nbr, nnbr, on):
    """Mark (``on``) or unmark the entry j of grain i's neighbour list, if present."""
    for q in range(nnbr[i]):
        e = nbr[i, q]
        if e == j or e == ~j:
            nbr[i, q] = ~j if on else j
            return


@njit(cache=True, nogil=True, error_model="numpy")
def mark_contacts(nbr, nnbr, contact_pairs, npair):
    """Clear every mark, then mark the entries of the live contacts (pairs i < j)."""
    for i in range(nnbr.shape[0]):
        for q in range(nnbr[i]):
            if nbr[i, q] < 0:
                nbr[i, q] = ~nbr[i, q]
    for p in range(npair):
        _set_mark(contact_pairs[p, 0], contact_pairs[p, 1], nbr, nnbr, True)


# Candidates for new contacts. Nearly every neighbour-list entry of a touching pair is a
# contact (marked), so the detection scans a list of the unmarked entries only, each as (grain,
# position in its list), in (grain, position) order, instead of the whole neighbour table: in a
# collision of BPCA aggregates ~0.15 such entries per grain against ~1.1 entries (and a cache
# line of the table) per grain. Entries marked since the list was made (contacts made) are
# skipped by their sign; the list is made again after every neighbour-list build and after
# contacts broke (which unmarks their entries), so it always holds every unmarked entry, and
# the contacts made, and their order, are exactly those of a scan of the whole table.
@njit(cache=True, nogil=True, error_model="numpy")
def list_candidates(nbr, nnbr, cand):
    """The unmarked entries of the neighbour list as rows (i, q) of ``cand`` (grown if too
    short), in (i, q) order; returns (cand, their number)."""
    k = 0
    for i in range(nnbr.shape[0]):
        for q in range(nnbr[i]):
            if nbr[i, q] >= 0:
                k += 1
    if k > cand.shape[0]:
        cand = np.empty((k + k // 2 + 1024, 2), np.int32)
    k = 0
    for i in range(nnbr.shape[0]):
        for q in range(nnbr[i]):
            if nbr[i, q] >= 0:
                cand[k, 0] = i
                cand[k, 1] = q
                k += 1
    return cand, k


@njit(cache=True, nogil=True, error_model="numpy")
def _touching(x, i, j, form2):
    dx = x[j, 0] - x[i, 0]
    dy = x[j, 1] - x[i, 1]
    dz = x[j, 2] - x[i, 2]
    d2 = dx * dx + dy * dy + dz * dz
    if HERTZ:
        return d2 < form2
    return d2 <= form2


@njit(cache=True, nogil=True, error_model="numpy")
def _count_block(b, x, nbr, cand, ncand, form2, counts):
    lo = b * BLOCK
    hi = min(ncand, lo + BLOCK)
    c = 0
    for k in range(lo, hi):
        i = cand[k, 0]
        j = nbr[i, cand[k, 1]]
        if j >= 0 and _touching(x, i, j, form2):
            c += 1
    counts[b] = c


@njit(cache=True, nogil=True, parallel=True, error_model="numpy")
def _count_par(nb, x, nbr, cand, ncand, form2, counts):
    for b in prange(nb):
        _count_block(np.int64(b), x, nbr, cand, ncand, form2, counts)


@njit(cache=True, nogil=True, error_model="numpy")
def _grow_pairs(contact_pairs, contact_state, need):
    cap = contact_pairs.shape[0]
    new_cap = max(need, cap + cap // 2 + 1024)
    contact_pairs2 = np.zeros((new_cap, 3), np.int32)
    contact_state2 = np.zeros((new_cap, contact_state.shape[1]), np.float64)
    for p in range(cap):
        for c in range(3):
            contact_pairs2[p, c] = contact_pairs[p, c]
        for c in range(contact_state.shape[1]):
            contact_state2[p, c] = contact_state[p, c]
    return contact_pairs2, contact_state2


@njit(cache=True, nogil=True, error_model="numpy")
def _grow_slots(slots):
    n, k = slots.shape
    s2 = np.zeros((n, k + max(4, k // 2)), np.int32)
    for i in range(n):
        for c in range(k):
            s2[i, c] = slots[i, c]
    return s2


@njit(cache=True, nogil=True, error_model="numpy")
def add_contact(i, j, x, contact_pairs, contact_state, slots, nslot, cnt, dtot, params):
    """Append contact (i, j), i < j, with fresh pointers; books the formation energy.

    Returns the (possibly reallocated) contact_pairs, contact_state, slots.
    """
    npair = cnt[K_NPAIR]
    if npair >= contact_pairs.shape[0]:
        contact_pairs, contact_state = _grow_pairs(contact_pairs, contact_state, npair + 1)
    if nslot[i] >= slots.shape[1] or nslot[j] >= slots.shape[1]:
        slots = _grow_slots(slots)
    p = npair
    contact_pairs[p, 0] = i
    contact_pairs[p, 1] = j
    contact_pairs[p, 2] = FLAG_NEW
    for c in range(contact_state.shape[1]):
        contact_state[p, c] = 0.0
    dx = x[j, 0] - x[i, 0]
    dy = x[j, 1] - x[i, 1]
    dz = x[j, 2] - x[i, 2]
    dist = math.sqrt(dx * dx + dy * dy + dz * dz)
    if POINTERS:
        inv = 1.0 / dist
        contact_state[p, C_N1] = dx * inv
        contact_state[p, C_N1 + 1] = dy * inv
        contact_state[p, C_N1 + 2] = dz * inv
        contact_state[p, C_N2] = -dx * inv
        contact_state[p, C_N2 + 1] = -dy * inv
        contact_state[p, C_N2 + 2] = -dz * inv
    slots[i, nslot[i]] = p
    nslot[i] += 1
    slots[j, nslot[j]] = p
    nslot[j] += 1
    cnt[K_NPAIR] = npair + 1
    cnt[K_FORMED] += 1
    return contact_pairs, contact_state, slots


@njit(cache=True, nogil=True, error_model="numpy")
def add_contacts(pairs, x, contact_pairs, contact_state, slots, nslot, cnt, params):
    """Append the initial contacts ``pairs`` (M, 2), i < j; their stored energy is part of the
    initial state, so no formation energy is booked."""
    scratch = np.zeros(NCHAN)
    for q in range(pairs.shape[0]):
        contact_pairs, contact_state, slots = add_contact(pairs[q, 0], pairs[q, 1], x,
                                                          contact_pairs, contact_state, slots,
                                                          nslot, cnt,
                                      scratch, params)
    return contact_pairs, contact_state, slots


@njit(cache=True, nogil=True, error_model="numpy")
def detect_new(x, nbr, cand, ncand, slots, nslot, contact_pairs, contact_state, cnt, dtot, params,
               counts):
    """Make contacts for touching pairs of the neighbour list that are not yet in contact
    (the candidates ``cand[:ncand]``, see :func:`list_candidates`); marks them. ``counts``
    needs a row per block of candidates."""
    form = params[P_FORM]
    form2 = form * form
    nb = _nblocks(ncand)
    if _parallel(ncand, params):
        _count_par(nb, x, nbr, cand, ncand, form2, counts)
    else:
        for b in range(nb):
            _count_block(b, x, nbr, cand, ncand, form2, counts)
    for b in range(nb):
        if counts[b] == 0:
            continue
        lo = b * BLOCK
        hi = min(ncand, lo + BLOCK)
        for k in range(lo, hi):
            i = cand[k, 0]
            q = cand[k, 1]
            j = nbr[i, q]
            if j >= 0 and _touching(x, i, j, form2):
                contact_pairs, contact_state, slots = add_contact(i, j, x, contact_pairs,
                                                                  contact_state, slots, nslot,
                                                                  cnt, dtot, params)
                nbr[i, q] = ~j
    return contact_pairs, contact_state, slots


@njit(cache=True, nogil=True, error_model="numpy")
def _drop_slot(g, p, slots, nslot):
    k_last = nslot[g] - 1
    for k in range(nslot[g]):
        if slots[g, k] == p:
            slots[g, k] = slots[g, k_last]
            nslot[g] = k_last
            return


@njit(cache=True, nogil=True, error_model="numpy")
def _rename_slot(g, old, new, slots, nslot):
    for k in range(nslot[g]):
        if slots[g, k] == old:
            slots[g, k] = new
            return


@njit(cache=True, nogil=True, error_model="numpy")
def _fold_dissipation(p, contact_state, dtot):
    dtot[D_BREAK] += contact_state[p, C_EBRK]
    dtot[D_FORM] += contact_state[p, C_DF]
    if ROLLING:
        dtot[D_ROLL] += contact_state[p, C_DR]
    if SLIDING:
        dtot[D_SLIDE] += contact_state[p, C_DS]
    if TWISTING:
        dtot[D_TWIST] += contact_state[p, C_DT]
    if DAMPING:
        dtot[D_DAMP] += contact_state[p, C_DD]


@njit(cache=True, nogil=True, error_model="numpy")
def remove_broken(contact_pairs, contact_state, pf, slots, nslot, cnt, dtot, pair_status, nbr,
                  nnbr):
    """Remove contacts flagged broken (highest index first, swap with last); fold their
    dissipation accumulators into the global totals; unmark their neighbour-list entries."""
    npair = cnt[K_NPAIR]
    nb = _nblocks(npair)
    for b in range(nb - 1, -1, -1):
        if pair_status[b, 0] == 0:
            continue
        lo = b * BLOCK
        hi = min(npair, lo + BLOCK)
        for p in range(hi - 1, lo - 1, -1):
            if contact_pairs[p, 2] != FLAG_BROKEN:
                continue
            _fold_dissipation(p, contact_state, dtot)
            i = contact_pairs[p, 0]
            j = contact_pairs[p, 1]
            _drop_slot(i, p, slots, nslot)
            _drop_slot(j, p, slots, nslot)
            _set_mark(i, j, nbr, nnbr, False)
            last = cnt[K_NPAIR] - 1
            if p != last:
                li = contact_pairs[last, 0]
                lj = contact_pairs[last, 1]
                for c in range(3):
                    contact_pairs[p, c] = contact_pairs[last, c]
                for c in range(contact_state.shape[1]):
                    contact_state[p, c] = contact_state[last, c]
                for c in range(pf.shape[1]):
                    pf[p, c] = pf[last, c]
                _rename_slot(li, last, p, slots, nslot)
                _rename_slot(lj, last, p, slots, nslot)
            cnt[K_NPAIR] = last
            cnt[K_BROKEN] += 1


# ============================================================================ step loop
@njit(cache=True, nogil=True, error_model="numpy")
def compute_forces(x, v, w, f, t, slots, nslot, contact_pairs, contact_state, cnt, dtot, params,
                   init, moving, grain_status_out,
                   wall_state, wall_table):
    """Forces/torques of the current state without moving anything.

    With ``init`` the damping bookkeeping is primed: the first evaluation's damping force acts
    in one half kick only, so the half kick that energies() counts as "already applied" is
    removed from the total here.
    """
    npair = cnt[K_NPAIR]
    pair_status = np.zeros((_nblocks(npair) + 1, 2), np.int64)
    # ``moving`` is False here; it is passed in (not written as a literal) so that numba
    # compiles one version of the contact and grain loops for both the static and the
    # time-stepping call sites
    pf = np.empty((npair, PF_COLS))
    pair_forces(npair, x, v, w, f, t, contact_pairs, contact_state, pf, params, moving,
                pair_status)
    grain_status = np.zeros(_nblocks(x.shape[0]), np.int64)
    grain_status_out[0] = reduce_kick(x, v, w, f, t, slots, nslot, contact_pairs, contact_state,
                                      pf, params, moving, grain_status, wall_state,
                               wall_table)
    if WALL and DAMPING and init:
        # as for the pairs below: the first wall damping forces act in one half kick only
        for i in range(x.shape[0]):
            dtot[D_DAMP] += _wall_pending_damping(i, v, w, f, t, params, wall_state, wall_table)
    if DAMPING and init:
        half_kick_v = 0.5 * params[P_DT] / params[P_MASS]
        for p in range(npair):
            i = contact_pairs[p, 0]
            j = contact_pairs[p, 1]
            half_kick_w = 0.5 * params[P_DT] / params[P_INERTIA]
            s_ = 0.0
            for d in range(3):
                s_ += contact_state[p, C_FD + d] * ((2.0 * v[i, d] - half_kick_v * f[i, d])
                                                    - (2.0 * v[j, d] - half_kick_v * f[j, d]))
                if HISTORY:
                    s_ -= contact_state[p, C_FT + d] * ((2.0 * v[i, d] - half_kick_v * f[i, d])
                                                        - (2.0 * v[j, d] - half_kick_v * f[j, d]))
                    s_ += contact_state[p, C_TT + d] * ((2.0 * w[i, d] - half_kick_w * t[i, d])
                                                        + (2.0 * w[j, d] - half_kick_w * t[j, d]))
            dtot[D_DAMP] += 0.25 * params[P_DT] * s_


@njit(cache=True, nogil=True, error_model="numpy")
def advance(x, v, w, f, t, xref, slots, nslot, nbr, nnbr, contact_pairs, contact_state, cnt, dtot,
            params,
            nsteps, status, moving, wall_state, wall_table):
    """Advance ``nsteps`` velocity-Verlet steps; stop early on a numerical problem.

    Returns the (possibly reallocated) tables (slots, nbr, contact_pairs, contact_state);
    ``status`` receives the code (params.ST_*), the offending grain/contact indices and the
    number of steps done.
    """
    n = x.shape[0]
    ngb = _nblocks(n)
    blkmax = np.zeros(ngb)
    blkbad = np.zeros(ngb, np.int64)
    grain_status = np.zeros(ngb, np.int64)
    pair_status = np.zeros((_nblocks(contact_pairs.shape[0]) + 1, 2), np.int64)
    half_skin2 = params[P_HALF_SKIN2]
    status[S_CODE] = ST_OK
    status[S_INDEX] = -1
    status[S_INDEX2] = -1
    status[S_DONE] = 0
    mark_contacts(nbr, nnbr, contact_pairs, cnt[K_NPAIR])
    cand, ncand = list_candidates(nbr, nnbr, np.empty((0, 2), np.int32))
    pf = np.empty((_pf_rows(cnt[K_NPAIR]), PF_COLS))
    counts = np.zeros(_nblocks(cand.shape[0]) + 1, np.int64)
    for s in range(nsteps):
        most, bad = kick_drift(x, v, w, f, t, xref, blkmax, blkbad, params)
        if bad >= 0:
            cnt[K_STEP] += 1
            status[S_DONE] = s + 1
            status[S_CODE] = ST_NAN
            status[S_INDEX] = bad
            return slots, nbr, contact_pairs, contact_state
        if most > half_skin2:
            nbr = build_half_list(x, params[P_CUTOFF], nbr, nnbr, params[P_PAR] > 0.0)
            for i in range(n):
                for d in range(3):
                    xref[i, d] = x[i, d]
            cnt[K_REBUILDS] += 1
            mark_contacts(nbr, nnbr, contact_pairs, cnt[K_NPAIR])
            cand, ncand = list_candidates(nbr, nnbr, cand)
        if counts.shape[0] < _nblocks(cand.shape[0]) + 1:
            counts = np.zeros(_nblocks(cand.shape[0]) + 1, np.int64)
        contact_pairs, contact_state, slots = detect_new(x, nbr, cand, ncand, slots, nslot,
                                                         contact_pairs, contact_state, cnt, dtot,
                                                         params, counts)
        if pair_status.shape[0] < _nblocks(contact_pairs.shape[0]) + 1:
            pair_status = np.zeros((_nblocks(contact_pairs.shape[0]) + 1, 2), np.int64)
        if pf.shape[0] < cnt[K_NPAIR]:
            pf = np.empty((_pf_rows(cnt[K_NPAIR]), PF_COLS))
        npair = cnt[K_NPAIR]
        nbroken, ovl = pair_forces(npair, x, v, w, f, t, contact_pairs, contact_state, pf, params,
                                   moving, pair_status)
        if nbroken > 0:
            remove_broken(contact_pairs, contact_state, pf, slots, nslot, cnt, dtot, pair_status,
                          nbr, nnbr)
            cand, ncand = list_candidates(nbr, nnbr, cand)
        bad = reduce_kick(x, v, w, f, t, slots, nslot, contact_pairs, contact_state, pf, params,
                          moving, grain_status, wall_state, wall_table)
        cnt[K_STEP] += 1
        status[S_DONE] = s + 1
        if bad >= 0:
            status[S_CODE] = ST_NAN
            status[S_INDEX] = bad
            return slots, nbr, contact_pairs, contact_state
        if ovl >= 0:
            status[S_CODE] = ST_OVERLAP
            status[S_INDEX] = contact_pairs[ovl, 0]
            status[S_INDEX2] = contact_pairs[ovl, 1]
            return slots, nbr, contact_pairs, contact_state
    return slots, nbr, contact_pairs, contact_state


# ============================================================================ energies
@njit(cache=True, nogil=True, error_model="numpy")
def _energy_grain_block(b, x, v, w, f, t, params, out, wall_state, wall_table):
    n = x.shape[0]
    lo = b * BLOCK
    hi = min(n, lo + BLOCK)
    m = params[P_MASS]
    inertia = params[P_INERTIA]
    r = params[P_RADIUS]
    kt = 0.0
    kr = 0.0
    ug = 0.0
    uw = 0.0
    dw = 0.0
    us = 0.0
    ds = 0.0
    eb = 0.0
    for i in range(lo, hi):
        kt += 0.5 * m * (v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1] + v[i, 2] * v[i, 2])
        kr += 0.5 * inertia * (w[i, 0] * w[i, 0] + w[i, 1] * w[i, 1] + w[i, 2] * w[i, 2])
        if GRAVITY:
            ug -= m * (params[P_GX] * x[i, 0] + params[P_GY] * x[i, 1] + params[P_GZ] * x[i, 2])
        if WALL:
            for k in range(wall_table.shape[0]):
                c0 = k * WC
                a = int(wall_table[k, W_AXIS])
                delta = r - wall_table[k, W_SIDE] * (x[i, a] - wall_table[k, W_POS])
                uw += hertz_energy(delta, wall_table[k, W_ESTAR], r)
                if DAMPING:
                    dw += wall_state[i, c0 + WS_DD]
                if WALL_FRICTION:
                    ds += wall_state[i, c0 + WS_DS]
                    eb += wall_state[i, c0 + WS_EB]
                    if wall_state[i, c0 + WS_IN] > 0.0 and delta > 0.0:
                        x2 = (wall_state[i, c0 + WS_XI] ** 2 + wall_state[i, c0 + WS_XI + 1] ** 2
                              + wall_state[i, c0 + WS_XI + 2] ** 2)
                        us += 0.5 * 8.0 * wall_table[k, W_GSTAR] * math.sqrt(r * delta) * x2
            if DAMPING:
                # booked work plus the pending half kick of the last damping forces
                dw -= _wall_pending_damping(i, v, w, f, t, params, wall_state, wall_table)
    out[b, 0] = kt
    out[b, 1] = kr
    out[b, 2] = ug
    out[b, 3] = uw
    out[b, 4] = dw
    out[b, 5] = us
    out[b, 6] = ds
    out[b, 7] = eb


@njit(cache=True, nogil=True, error_model="numpy")
def _energy_pair_block(b, npair, x, v, w, f, t, contact_pairs, contact_state, params, out):
    lo = b * BLOCK
    hi = min(npair, lo + BLOCK)
    r = params[P_RADIUS]
    red_r = params[P_RED_R]
    dt = params[P_DT]
    half_kick_v = 0.5 * dt / params[P_MASS]
    half_kick_w = 0.5 * dt / params[P_INERTIA]
    acc = np.zeros(9)
    for p in range(lo, hi):
        i = contact_pairs[p, 0]
        j = contact_pairs[p, 1]
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        dz = x[j, 2] - x[i, 2]
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        nc = (dx / dist, dy / dist, dz / dist)
        delta = 2.0 * r - dist
        acc[0] += _normal_energy(delta, params)
        if POINTERS:
            n1 = _vec(contact_state, p, C_N1)
            n2 = _vec(contact_state, p, C_N2)
            if SLIDING:
                z, _wn = sliding_displacement(n1, n2, nc, r)
                acc[1] += 0.5 * params[P_KS] * dot(z, z)
            if ROLLING:
                xi = rolling_displacement(n1, n2, red_r)
                acc[2] += 0.5 * params[P_KR] * dot(xi, xi)
        if TWISTING:
            acc[3] += 0.5 * params[P_KT] * contact_state[p, C_PHI] * contact_state[p, C_PHI]
        if HISTORY:
            if delta > 0.0:
                xi = _vec(contact_state, p, C_XI)
                acc[1] += 0.5 * 8.0 * params[P_GSTAR] * math.sqrt(red_r * delta) * dot(xi, xi)
        if ROLLING:
            acc[4] += contact_state[p, C_DR]
        if SLIDING:
            acc[5] += contact_state[p, C_DS]
        if TWISTING:
            acc[6] += contact_state[p, C_DT]
        if DAMPING:
            acc[7] += contact_state[p, C_DD]
            # pending: the last damping force has acted in one half kick so far,
            # work (dt/4) f_d . (v_(k-1/2) + v_k) with v_(k-1/2) = v_k - h F_k
            s_ = 0.0
            for d in range(3):
                s_ += contact_state[p, C_FD + d] * ((2.0 * v[i, d] - half_kick_v * f[i, d])
                                                    - (2.0 * v[j, d] - half_kick_v * f[j, d]))
            if HISTORY:
                for d in range(3):
                    s_ -= contact_state[p, C_FT + d] * ((2.0 * v[i, d] - half_kick_v * f[i, d])
                                                        - (2.0 * v[j, d] - half_kick_v * f[j, d]))
                    s_ += contact_state[p, C_TT + d] * ((2.0 * w[i, d] - half_kick_w * t[i, d])
                                                        + (2.0 * w[j, d] - half_kick_w * t[j, d]))
            acc[7] -= 0.25 * dt * s_
        acc[8] += contact_state[p, C_DF]
        if contact_pairs[p, 2] == FLAG_FRESH:
            # pending: kinetic work of the formation step's half kick
            acc[8] -= 0.25 * dt * _kick_work(p, i, j, v, w, f, t, contact_state, half_kick_v,
                                             half_kick_w, 1.0)
    for c in range(9):
        out[b, c] = acc[c]


@njit(cache=True, nogil=True, error_model="numpy")
def energies(x, v, w, f, t, contact_pairs, contact_state, cnt, dtot, params, wall_state,
             wall_table):
    """Energy bookkeeping of the synchronised state [J]: array of
    (K_trans, K_rot, U_gravity, U_normal, U_sliding, U_rolling, U_twisting,
     D_breaking, D_formation, D_rolling, D_sliding, D_twisting, D_damping)."""
    npair = cnt[K_NPAIR]
    og = np.zeros((_nblocks(x.shape[0]), 8))
    op = np.zeros((_nblocks(npair), 9))
    # serial: energies are evaluated every energy_check_every steps only
    for b in range(og.shape[0]):
        _energy_grain_block(b, x, v, w, f, t, params, og, wall_state, wall_table)
    for b in range(op.shape[0]):
        _energy_pair_block(b, npair, x, v, w, f, t, contact_pairs, contact_state, params, op)
    g = np.zeros(8)
    q = np.zeros(9)
    for b in range(og.shape[0]):
        for c in range(8):
            g[c] += og[b, c]
    for b in range(op.shape[0]):
        for c in range(9):
            q[c] += op[b, c]
    out = np.zeros(13)
    out[0] = g[0]
    out[1] = g[1]
    out[2] = g[2]
    out[3] = q[0] + g[3]     # the wall's elastic energy (0 without a wall)
    out[4] = q[1] + g[5]     # wall history springs (0 without wall friction)
    out[5] = q[2]
    out[6] = q[3]
    out[7] = dtot[D_BREAK] + g[7]
    out[8] = dtot[D_FORM] + q[8]
    out[9] = dtot[D_ROLL] + q[4]
    out[10] = dtot[D_SLIDE] + q[5] + g[6]
    out[11] = dtot[D_TWIST] + q[6]
    out[12] = dtot[D_DAMP] + q[7] + g[4]
    return out


# ============================================================================ entry point
MODE_RUN = 0          # advance nsteps steps
MODE_EVALUATE = 1     # forces of the current state (no bookkeeping)
MODE_INIT = 2         # add the initial contacts ``pairs``, forces, prime the bookkeeping
MODE_ENERGIES = 3     # energy vector into ``eout``


@njit(cache=True, nogil=True, error_model="numpy")
def call(mode, nsteps, x, v, w, f, t, xref, slots, nslot, nbr, nnbr, contact_pairs, contact_state,
         cnt, dtot, params,
         status, pairs, eout, wall_state, wall_table):
    """The one compiled entry point of an effect set (a single entry point means the whole
    call tree is compiled and optimised once, not once per Python-facing function).

    Returns the possibly reallocated tables (slots, nbr, contact_pairs, contact_state).
    """
    moving = mode == MODE_RUN          # a runtime bool (see compute_forces)
    if moving:
        return advance(x, v, w, f, t, xref, slots, nslot, nbr, nnbr, contact_pairs, contact_state,
                       cnt, dtot, params,
                       nsteps, status, moving, wall_state, wall_table)
    if mode == MODE_INIT:
        contact_pairs, contact_state, slots = add_contacts(pairs, x, contact_pairs, contact_state,
                                                           slots, nslot, cnt, params)
    if mode == MODE_ENERGIES:
        e = energies(x, v, w, f, t, contact_pairs, contact_state, cnt, dtot, params, wall_state,
                     wall_table)
        for c in range(e.shape[0]):
            eout[c] = e[c]
        return slots, nbr, contact_pairs, contact_state
    gs = np.zeros(1, np.int64)
    compute_forces(x, v, w, f, t, slots, nslot, contact_pairs, contact_state, cnt, dtot, params,
                   mode == MODE_INIT,
                   moving, gs, wall_state, wall_table)
    status[S_CODE] = ST_OK if gs[0] < 0 else ST_NAN
    status[S_INDEX] = gs[0]
    return slots, nbr, contact_pairs, contact_state
