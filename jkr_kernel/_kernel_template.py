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

import numpy as np
from numba import njit, prange

from jkr_kernel.contact_jkr import (hertz_energy, hertz_force, jkr_energy, jkr_force_y,
                                    jkr_y_warm)
from jkr_kernel.neighbors import build_half_list
from jkr_kernel.params import (BLOCK, PAR_MIN, D_BREAK, D_DAMP, D_FORM, D_ROLL, D_SLIDE, D_TWIST,
                               FLAG_BROKEN, FLAG_FRESH, FLAG_LIVE, FLAG_NEW, K_BROKEN, K_FORMED, K_NPAIR,
                               K_REBUILDS, K_STEP, NCHAN, P_BETA, P_CUTOFF, P_DELTA0, P_DELTAC,
                               P_DT, P_ESTAR, P_ETA, P_FC, P_FORM, P_GSTAR, P_GX, P_GY, P_GZ,
                               P_HALF_SKIN2, P_INERTIA, P_KR, P_KS, P_KT, P_MASS, P_MAX_OVERLAP,
                               P_MU, P_PAR, P_PHIC, P_RADIUS, P_RED_M, P_RED_R, P_XIR2,
                               P_XIS2, S_CODE,
                               S_DONE, S_INDEX, S_INDEX2, ST_NAN, ST_OK, ST_OVERLAP, W_AXIS,
                               W_BETA, W_ESTAR, W_GSTAR, W_MU, W_POS, W_SIDE)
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
def _parallel(n, prm):
    """Enter a parallel region only for enough work: waking worker threads costs far more
    than a few blocks of work, and on a busy machine a descheduled worker stalls the region.
    prm[P_PAR] is set by the caller from numba.get_num_threads() (calling that inside the
    kernel would make it uncacheable)."""
    return n >= PAR_MIN and prm[P_PAR] > 0.0


@njit(cache=True, nogil=True, error_model="numpy")
def _tangential_energy(n1, n2, nc, phi, prm):
    """Stored sliding + rolling (+ twisting) spring energy of one JKR contact [J]."""
    e = 0.0
    if SLIDING:
        z, _wn = sliding_displacement(n1, n2, nc, prm[P_RADIUS])
        e += 0.5 * prm[P_KS] * dot(z, z)
    if ROLLING:
        xi = rolling_displacement(n1, n2, prm[P_RED_R])
        e += 0.5 * prm[P_KR] * dot(xi, xi)
    if TWISTING:
        e += 0.5 * prm[P_KT] * phi * phi
    return e


@njit(cache=True, nogil=True, error_model="numpy")
def _sr_energy(n1, n2, nc, prm):
    """Sliding + rolling spring energy (the two springs a pointer correction can change)."""
    e = 0.0
    if SLIDING:
        z, _wn = sliding_displacement(n1, n2, nc, prm[P_RADIUS])
        e += 0.5 * prm[P_KS] * dot(z, z)
    if ROLLING:
        xi = rolling_displacement(n1, n2, prm[P_RED_R])
        e += 0.5 * prm[P_KR] * dot(xi, xi)
    return e


@njit(cache=True, nogil=True, error_model="numpy")
def _normal_energy(delta, prm):
    if HERTZ:
        return hertz_energy(delta, prm[P_ESTAR], prm[P_RED_R])
    return jkr_energy(delta, prm[P_FC], prm[P_DELTA0])


# ============================================================================ drift
@njit(cache=True, nogil=True, error_model="numpy")
def _kick_drift_block(b, x, v, w, f, t, xref, blkmax, blkbad, prm):
    n = x.shape[0]
    lo = b * BLOCK
    hi = min(n, lo + BLOCK)
    dt = prm[P_DT]
    hm = 0.5 * dt / prm[P_MASS]
    hi_ = 0.5 * dt / prm[P_INERTIA]
    most = 0.0
    bad = -1
    for i in range(lo, hi):
        for d in range(3):
            v[i, d] += hm * f[i, d]
            x[i, d] += dt * v[i, d]
        if TORQUES:
            for d in range(3):
                w[i, d] += hi_ * t[i, d]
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
def _kick_drift_par(x, v, w, f, t, xref, blkmax, blkbad, prm):
    for b in prange(blkmax.shape[0]):
        _kick_drift_block(np.int64(b), x, v, w, f, t, xref, blkmax, blkbad, prm)


@njit(cache=True, nogil=True, error_model="numpy")
def kick_drift(x, v, w, f, t, xref, blkmax, blkbad, prm):
    """Half kick v += dt F/(2m), omega += dt T/(2I); drift x += dt v (the rotation of each grain
    by omega dt is applied to its contact pointers in the pair loop).

    Returns the largest squared displacement since the last neighbour-list build [m^2] and
    the first grain whose position or velocity is not finite (-1 if none).
    """
    if _parallel(x.shape[0], prm):
        _kick_drift_par(x, v, w, f, t, xref, blkmax, blkbad, prm)
    else:
        for b in range(blkmax.shape[0]):
            _kick_drift_block(b, x, v, w, f, t, xref, blkmax, blkbad, prm)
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
def _kick_work(p, i, j, v, w, f, t, pf, hm, hI, c):
    """sum over grains of F_pair . (2 u - c h F_grain), u the current (half-step or synchronised)
    velocities; times dt/4 this is the exact kinetic-energy change caused by the contact's
    conservative force in one half kick (see README, "exact bookkeeping")."""
    fi = _vec(pf, p, C_F)
    if DAMPING:
        fi = (fi[0] - pf[p, C_FD], fi[1] - pf[p, C_FD + 1], fi[2] - pf[p, C_FD + 2])
        if HISTORY:
            fi = (fi[0] + pf[p, C_FT], fi[1] + pf[p, C_FT + 1], fi[2] + pf[p, C_FT + 2])
    s = 0.0
    for d in range(3):
        s += fi[d] * ((2.0 * v[i, d] - c * hm * f[i, d]) - (2.0 * v[j, d] - c * hm * f[j, d]))
    if TORQUES:
        for d in range(3):
            tid = pf[p, C_TI + d]
            tjd = pf[p, C_TJ + d]
            if DAMPING and HISTORY:
                tid -= pf[p, C_TT + d]
                tjd -= pf[p, C_TT + d]
            s += tid * (2.0 * w[i, d] - c * hI * t[i, d])
            s += tjd * (2.0 * w[j, d] - c * hI * t[j, d])
    return s


@njit(cache=True, nogil=True, error_model="numpy")
def _zero_forces(p, pf):
    for c in range(C_F, C_F + 3):
        pf[p, c] = 0.0
    if TORQUES:
        for c in range(3):
            pf[p, C_TI + c] = 0.0
            pf[p, C_TJ + c] = 0.0
    if DAMPING:
        for c in range(3):
            pf[p, C_FD + c] = 0.0
        if HISTORY:
            for c in range(3):
                pf[p, C_FT + c] = 0.0
                pf[p, C_TT + c] = 0.0


@njit(cache=True, nogil=True, error_model="numpy")
def _previous_energy(p, i, j, x, v, pf, prm):
    """Stored energy of contact p at the previous evaluation; positions are recovered exactly
    (to round-off) as x - dt v_(k+1/2), pointers and twist are still the stored ones."""
    dt = prm[P_DT]
    dx = (x[j, 0] - dt * v[j, 0]) - (x[i, 0] - dt * v[i, 0])
    dy = (x[j, 1] - dt * v[j, 1]) - (x[i, 1] - dt * v[i, 1])
    dz = (x[j, 2] - dt * v[j, 2]) - (x[i, 2] - dt * v[i, 2])
    dist = math.sqrt(dx * dx + dy * dy + dz * dz)
    nc = (dx / dist, dy / dist, dz / dist)
    delta = 2.0 * prm[P_RADIUS] - dist
    e = _normal_energy(delta, prm)
    if POINTERS:
        e += _sr_energy(_vec(pf, p, C_N1), _vec(pf, p, C_N2), nc, prm)
    if TWISTING:
        e += 0.5 * prm[P_KT] * pf[p, C_PHI] * pf[p, C_PHI]
    if HISTORY:
        if delta > 0.0:
            xi = _vec(pf, p, C_XI)
            e += 0.5 * 8.0 * prm[P_GSTAR] * math.sqrt(prm[P_RED_R] * delta) * dot(xi, xi)
    return e


@njit(cache=True, nogil=True, error_model="numpy")
def _pair_block(b, npair, x, v, w, f, t, pint, pf, prm, rotate, pstat):
    lo = b * BLOCK
    hi = min(npair, lo + BLOCK)
    r = prm[P_RADIUS]
    two_r = 2.0 * r
    dt = prm[P_DT]
    red_r = prm[P_RED_R]
    hm = 0.5 * dt / prm[P_MASS]
    hI = 0.5 * dt / prm[P_INERTIA]
    nbroken = 0
    first_ovl = -1
    for p in range(lo, hi):
        i = pint[p, 0]
        j = pint[p, 1]
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        dz = x[j, 2] - x[i, 2]
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        inv = 1.0 / dist
        nc = (dx * inv, dy * inv, dz * inv)
        delta = two_r - dist
        flag = pint[p, 2]
        if not rotate:
            flag = FLAG_LIVE

        # ---- exact bookkeeping of the previous evaluation (v holds v_(k+1/2), f holds F_k)
        if rotate:
            if DAMPING:
                # the damping force of evaluation k acted in two half kicks, work dt f_d . v_k
                vi = _vsync(v, f, i, hm)
                vj = _vsync(v, f, j, hm)
                pf[p, C_DD] -= dt * (pf[p, C_FD] * (vi[0] - vj[0]) + pf[p, C_FD + 1] * (vi[1] - vj[1])
                                     + pf[p, C_FD + 2] * (vi[2] - vj[2]))
                if HISTORY:
                    # tangential dashpot: force f on j, torque T on both grains
                    wk = 0.0
                    for d in range(3):
                        wk += pf[p, C_FT + d] * (vj[d] - vi[d])
                        wk += pf[p, C_TT + d] * ((w[i, d] - hI * t[i, d]) + (w[j, d] - hI * t[j, d]))
                    pf[p, C_DD] -= dt * wk
            if flag == FLAG_FRESH:
                # kinetic work of the formation step's half kick, (dt/4) f.(v_(k-1/2) + v_k)
                pf[p, C_DF] -= 0.25 * dt * _kick_work(p, i, j, v, w, f, t, pf, hm, hI, 3.0)

        # ---- end of contact
        if HERTZ:
            broken = delta <= 0.0
        else:
            broken = delta < -prm[P_DELTAC]
        if broken:
            # eq. 10: the contact breaks and everything it stored is dissipated; booked as the
            # stored energy at the last evaluation minus the kinetic work of its last half kick
            # (dt/4) f.(v_k + v_(k+1/2)), which closes the total exactly
            e = _previous_energy(p, i, j, x, v, pf, prm)
            pf[p, C_EBRK] += e - 0.25 * dt * _kick_work(p, i, j, v, w, f, t, pf, hm, hI, 1.0)
            pint[p, 2] = FLAG_BROKEN
            nbroken += 1
            _zero_forces(p, pf)
            continue
        if delta > prm[P_MAX_OVERLAP] and first_ovl < 0:
            first_ovl = p
        advance_state = rotate and flag != FLAG_NEW

        # ---- contact pointers rotate with their grains (exact rotation of the drift)
        n1 = (0.0, 0.0, 0.0)
        n2 = (0.0, 0.0, 0.0)
        if POINTERS:
            n1 = _vec(pf, p, C_N1)
            n2 = _vec(pf, p, C_N2)
            if advance_state:
                # the drift rotated grain g by omega_g dt (omega constant during the drift)
                n1 = renormalized(rotate_vector(n1, w[i, 0] * dt, w[i, 1] * dt, w[i, 2] * dt))
                n2 = renormalized(rotate_vector(n2, w[j, 0] * dt, w[j, 1] * dt, w[j, 2] * dt))
        phi = 0.0
        if TWISTING:
            phi = pf[p, C_PHI]
            if advance_state:
                # (omega_i - omega_j).n_c at the middle of the drift: the normal moved by
                # dt (I - n_c n_c) v_rel / d during it, so n_mid = n_c - dt/(2d) (I - n_c n_c) v_rel
                # + O(dt^2) (second order like the rest of the step, no sqrt needed)
                rvx = v[j, 0] - v[i, 0]
                rvy = v[j, 1] - v[i, 1]
                rvz = v[j, 2] - v[i, 2]
                rvn = rvx * nc[0] + rvy * nc[1] + rvz * nc[2]
                hd = 0.5 * dt * inv
                mx = nc[0] - hd * (rvx - rvn * nc[0])
                my = nc[1] - hd * (rvy - rvn * nc[1])
                mz = nc[2] - hd * (rvz - rvn * nc[2])
                phi += dt * ((w[i, 0] - w[j, 0]) * mx + (w[i, 1] - w[j, 1]) * my
                             + (w[i, 2] - w[j, 2]) * mz)

        # ---- normal force (eq. 6 / eq. 4), positive = repulsive
        if HERTZ:
            fn = hertz_force(delta, prm[P_ESTAR], red_r)
        else:
            y = jkr_y_warm(delta / prm[P_DELTA0], pf[p, C_Y])
            pf[p, C_Y] = y
            fn = jkr_force_y(y, prm[P_FC])
        if DAMPING:
            # normal velocity at the time of the force, v_(k+1) ~ v_(k+1/2) + dt F_k/(2m): using
            # the half-step velocity itself (as LAMMPS/LIGGGHTS do) lags by dt/2 and biases the
            # restitution by O(dt) (-3 % for e = 0.2 at dt = tau/50). The bookkeeping books the
            # work of whatever force was applied, so it stays exact either way.
            if rotate:
                vn = 0.0
                for d in range(3):
                    vn += ((v[j, d] + hm * f[j, d]) - (v[i, d] + hm * f[i, d])) * nc[d]
            else:
                vn = ((v[j, 0] - v[i, 0]) * nc[0] + (v[j, 1] - v[i, 1]) * nc[1]
                      + (v[j, 2] - v[i, 2]) * nc[2])
            if HERTZ:
                # LIGGGHTS: gamma_n = -2 sqrt(5/6) beta sqrt(S_n m*), S_n = 2 E* sqrt(R delta)
                s_n = 2.0 * prm[P_ESTAR] * math.sqrt(red_r * delta)
                eta = -2.0 * SQRT_5_6 * prm[P_BETA] * math.sqrt(s_n * prm[P_RED_M])
            else:
                eta = prm[P_ETA]
            fdn = eta * vn
            fn -= fdn
            # damping force on i (+eta v_n n_c), kept for the exact work bookkeeping
            pf[p, C_FD] = fdn * nc[0]
            pf[p, C_FD + 1] = fdn * nc[1]
            pf[p, C_FD + 2] = fdn * nc[2]
        fj = (fn * nc[0], fn * nc[1], fn * nc[2])
        ti = (0.0, 0.0, 0.0)
        tj = (0.0, 0.0, 0.0)

        # ---- JKR tangential springs with pointer corrections
        if POINTERS:
            if SLIDING and not ROLLING:
                n1, n2 = reanchor_free_rolling(n1, n2, nc)
            if ROLLING and not SLIDING:
                n1, n2 = reanchor_free_sliding(n1, n2, nc)
            # Plastic steps. The drift has carried the spring from the limit to |d| > d_c;
            # Verlet applies the force at the limit at both ends of the step, so the kinetic
            # energy it removed is k d_c (|d| - d_c) (the work against the capped force), which
            # is what is booked (Seizinger's form). Booking (k/2)(|d|^2 - d_c^2) instead would
            # count (k/2)(v dt)^2 too much in every plastic step, an O(dt) drift of the total.
            # The small change a correction makes in the other spring is booked exactly.
            if SLIDING:
                z, wn = sliding_displacement(n1, n2, nc, r)
                z2 = dot(z, z)
                if z2 > prm[P_XIS2]:
                    zc = math.sqrt(prm[P_XIS2])
                    zm = math.sqrt(z2)
                    e_other = 0.0
                    if ROLLING:
                        q = rolling_displacement(n1, n2, red_r)
                        e_other = 0.5 * prm[P_KR] * dot(q, q)
                    n1, n2 = slide_correct(n1, n2, nc, zc / zm)
                    if ROLLING:
                        q = rolling_displacement(n1, n2, red_r)
                        e_other -= 0.5 * prm[P_KR] * dot(q, q)
                    pf[p, C_DS] += prm[P_KS] * zc * (zm - zc) + e_other
            if ROLLING:
                xi = rolling_displacement(n1, n2, red_r)
                x2 = dot(xi, xi)
                if x2 > prm[P_XIR2]:
                    xc = math.sqrt(prm[P_XIR2])
                    xm = math.sqrt(x2)
                    e_other = 0.0
                    if SLIDING:
                        q, _wn = sliding_displacement(n1, n2, nc, r)
                        e_other = 0.5 * prm[P_KS] * dot(q, q)
                    n1, n2 = roll_correct(n1, n2, xc / xm)
                    if SLIDING:
                        q, _wn = sliding_displacement(n1, n2, nc, r)
                        e_other -= 0.5 * prm[P_KS] * dot(q, q)
                    pf[p, C_DR] += prm[P_KR] * xc * (xm - xc) + e_other
                xi = rolling_displacement(n1, n2, red_r)
                a, c_ = rolling_torques(n1, n2, xi, red_r, prm[P_KR])
                ti = (ti[0] + a[0], ti[1] + a[1], ti[2] + a[2])
                tj = (tj[0] + c_[0], tj[1] + c_[1], tj[2] + c_[2])
            if SLIDING:
                z, wn = sliding_displacement(n1, n2, nc, r)
                fs, a, c_ = sliding_force_torques(n1, n2, z, wn, dist, r, prm[P_KS])
                fj = (fj[0] + fs[0], fj[1] + fs[1], fj[2] + fs[2])
                ti = (ti[0] + a[0], ti[1] + a[1], ti[2] + a[2])
                tj = (tj[0] + c_[0], tj[1] + c_[1], tj[2] + c_[2])
            _put(pf, p, C_N1, n1)
            _put(pf, p, C_N2, n2)
        if TWISTING:
            phic = prm[P_PHIC]
            if phi > phic or phi < -phic:
                lim = phic if phi > 0.0 else -phic
                pf[p, C_DT] += prm[P_KT] * phic * (abs(phi) - phic)
                phi = lim
            pf[p, C_PHI] = phi
            kp = prm[P_KT] * phi
            ti = (ti[0] - kp * nc[0], ti[1] - kp * nc[1], ti[2] - kp * nc[2])
            tj = (tj[0] + kp * nc[0], tj[1] + kp * nc[1], tj[2] + kp * nc[2])

        # ---- Hertz tangential history spring with Coulomb limit (LIGGGHTS-like)
        if HISTORY:
            # velocity of j's contact point relative to i's: v_j - v_i - r (w_i + w_j) x n_c
            wsum = (w[i, 0] + w[j, 0], w[i, 1] + w[j, 1], w[i, 2] + w[j, 2])
            rc = cross(wsum, nc)
            vc = (v[j, 0] - v[i, 0] - r * rc[0], v[j, 1] - v[i, 1] - r * rc[1],
                  v[j, 2] - v[i, 2] - r * rc[2])
            vcn = dot(vc, nc)
            vt = (vc[0] - vcn * nc[0], vc[1] - vcn * nc[1], vc[2] - vcn * nc[2])
            xi = _vec(pf, p, C_XI)
            m0 = dot(xi, xi)
            kt = 8.0 * prm[P_GSTAR] * math.sqrt(red_r * delta)
            if advance_state and m0 > 0.0:
                # k_t = 8 G* sqrt(R delta) follows the compression, so the spring energy changes
                # by |xi|^2 (k_t,new - k_t,old)/2 without any work (the history spring is not a
                # potential; LIGGGHTS has the same model). Booked in the sliding channel, with
                # the compression of the previous evaluation recovered from x - dt v.
                ox = dx - dt * (v[j, 0] - v[i, 0])
                oy = dy - dt * (v[j, 1] - v[i, 1])
                oz = dz - dt * (v[j, 2] - v[i, 2])
                d_old = two_r - math.sqrt(ox * ox + oy * oy + oz * oz)
                kt_old = 8.0 * prm[P_GSTAR] * math.sqrt(red_r * max(d_old, 0.0))
                pf[p, C_DS] -= 0.5 * m0 * (kt - kt_old)
            if m0 > 0.0:
                # keep the history in the current tangent plane, preserving its length
                xn = dot(xi, nc)
                xi = (xi[0] - xn * nc[0], xi[1] - xn * nc[1], xi[2] - xn * nc[2])
                m1 = dot(xi, xi)
                if m1 > 0.0:
                    sc = math.sqrt(m0 / m1)
                    xi = (xi[0] * sc, xi[1] * sc, xi[2] * sc)
            if advance_state:
                xi = (xi[0] + vt[0] * dt, xi[1] + vt[1] * dt, xi[2] + vt[2] * dt)
            # LIGGGHTS' tangential_model_history: the spring alone is held to the Coulomb
            # limit (eq. 3); a sliding contact has no tangential dashpot. (Capping spring plus
            # dashpot, as LAMMPS' gran/hertz/history does, re-sets the spring to
            # -(F_cap + gamma_t v_t)/k_t, which can store more energy than before without any
            # work: in a settling pile that put 25 % of the dissipated energy out of balance.)
            fmax = prm[P_MU] * abs(fn)
            m_before = math.sqrt(dot(xi, xi))
            ftd = (0.0, 0.0, 0.0)
            if kt * m_before > fmax:
                sc = fmax / (kt * m_before)
                xi = (xi[0] * sc, xi[1] * sc, xi[2] * sc)
                m_after = math.sqrt(dot(xi, xi))
                # work against the capped spring force (same reasoning as the JKR springs)
                pf[p, C_DS] += kt * m_after * (m_before - m_after)
            elif DAMPING:
                gt = -2.0 * SQRT_5_6 * prm[P_BETA] * math.sqrt(kt * prm[P_RED_M])
                ftd = (-gt * vt[0], -gt * vt[1], -gt * vt[2])
            if DAMPING:
                # its work is booked exactly one step later (see the normal dashpot)
                _put(pf, p, C_FT, ftd)
                q = cross(nc, ftd)
                _put(pf, p, C_TT, (-r * q[0], -r * q[1], -r * q[2]))
            ft = (-kt * xi[0] + ftd[0], -kt * xi[1] + ftd[1], -kt * xi[2] + ftd[2])
            _put(pf, p, C_XI, xi)
            fj = (fj[0] + ft[0], fj[1] + ft[1], fj[2] + ft[2])
            tq = cross(nc, ft)
            ti = (ti[0] - r * tq[0], ti[1] - r * tq[1], ti[2] - r * tq[2])
            tj = (tj[0] - r * tq[0], tj[1] - r * tq[1], tj[2] - r * tq[2])

        # ---- store: force on i (j gets the opposite), torques on i and j
        pf[p, C_F] = -fj[0]
        pf[p, C_F + 1] = -fj[1]
        pf[p, C_F + 2] = -fj[2]
        if TORQUES:
            _put(pf, p, C_TI, ti)
            _put(pf, p, C_TJ, tj)
        if flag == FLAG_NEW and rotate:
            # discrete-time formation: the contact is first seen at delta >= 0, not at 0
            pf[p, C_DF] -= _normal_energy(delta, prm)
            pint[p, 2] = FLAG_FRESH
        else:
            pint[p, 2] = FLAG_LIVE
    pstat[b, 0] = nbroken
    pstat[b, 1] = first_ovl


@njit(cache=True, nogil=True, parallel=True, error_model="numpy")
def _pair_par(nb, npair, x, v, w, f, t, pint, pf, prm, rotate, pstat):
    for b in prange(nb):
        _pair_block(np.int64(b), npair, x, v, w, f, t, pint, pf, prm, rotate, pstat)


@njit(cache=True, nogil=True, error_model="numpy")
def pair_forces(npair, x, v, w, f, t, pint, pf, prm, rotate, pstat):
    """Evaluate all contacts; return (number broken, first over-compressed contact or -1).

    ``rotate`` is True inside a time step (pointers rotate, bookkeeping runs) and False for a
    static evaluation of the current state."""
    nb = _nblocks(npair)
    if _parallel(npair, prm):
        _pair_par(nb, npair, x, v, w, f, t, pint, pf, prm, rotate, pstat)
    else:
        for b in range(nb):
            _pair_block(b, npair, x, v, w, f, t, pint, pf, prm, rotate, pstat)
    nbroken = 0
    ovl = -1
    for b in range(nb):
        nbroken += pstat[b, 0]
        if ovl < 0 and pstat[b, 1] >= 0:
            ovl = pstat[b, 1]
    return nbroken, ovl


# ============================================================================ plane walls
@njit(cache=True, nogil=True, error_model="numpy")
def _wall_tangential(i, c0, nrm, delta, fn, x, v, w, f, t, prm, kick, wst, wp, k):
    """Tangential force and torque of wall ``wp[k]`` on grain i (LIGGGHTS' history model, see
    walls.py); updates the wall state block ``c0`` of grain i and books its energies:
    the k_t change (the history spring is not a potential), the Coulomb cut-back and, at
    separation, the spring energy left (the stored energy at the last evaluation minus the
    work of its last half kick, as for a pair breaking)."""
    r = prm[P_RADIUS]
    dt = prm[P_DT]
    hm = 0.5 * dt / prm[P_MASS]
    hI = 0.5 * dt / prm[P_INERTIA]
    was_in = wst[i, c0 + WS_IN] > 0.0
    if delta <= 0.0 and not was_in:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    a = int(wp[k, W_AXIS])
    side = wp[k, W_SIDE]
    xi = (wst[i, c0 + WS_XI], wst[i, c0 + WS_XI + 1], wst[i, c0 + WS_XI + 2])
    kt_old = 0.0
    if kick and was_in:
        # compression of the previous evaluation, recovered from x - dt v_(k+1/2)
        d_old = r - side * (x[i, a] - dt * v[i, a] - wp[k, W_POS])
        kt_old = 8.0 * wp[k, W_GSTAR] * math.sqrt(r * max(d_old, 0.0))
    if delta <= 0.0:
        if kick and was_in:
            fs = (-kt_old * xi[0], -kt_old * xi[1], -kt_old * xi[2])
            q = cross(nrm, fs)
            kw = 0.0
            for d in range(3):
                kw += fs[d] * (2.0 * v[i, d] - hm * f[i, d])
                kw += -r * q[d] * (2.0 * w[i, d] - hI * t[i, d])
            wst[i, c0 + WS_EB] += 0.5 * kt_old * dot(xi, xi) - 0.25 * dt * kw
        for d in range(3):
            wst[i, c0 + WS_XI + d] = 0.0
            wst[i, c0 + WS_FT + d] = 0.0
            wst[i, c0 + WS_TT + d] = 0.0
        wst[i, c0 + WS_IN] = 0.0
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    # velocity of the grain's contact point (x - r n) relative to the wall, tangential part
    vv = (v[i, 0], v[i, 1], v[i, 2])
    wxn = cross((w[i, 0], w[i, 1], w[i, 2]), nrm)
    vn = dot(vv, nrm)
    vt = (vv[0] - vn * nrm[0] - r * wxn[0], vv[1] - vn * nrm[1] - r * wxn[1],
          vv[2] - vn * nrm[2] - r * wxn[2])
    kt = 8.0 * wp[k, W_GSTAR] * math.sqrt(r * delta)
    xi_old = xi
    advance = kick and was_in
    if advance:
        # the plane does not turn: xi stays in it (v_t is tangential)
        xi = (xi[0] + vt[0] * dt, xi[1] + vt[1] * dt, xi[2] + vt[2] * dt)
    xi_adv = xi
    ftd = (0.0, 0.0, 0.0)
    fmax = wp[k, W_MU] * abs(fn)
    m_before = math.sqrt(dot(xi, xi))
    if kt * m_before > fmax:
        # sliding: the spring is cut back to the Coulomb limit (eq. 3), no dashpot (LIGGGHTS)
        sc = fmax / (kt * m_before)
        xi = (xi[0] * sc, xi[1] * sc, xi[2] * sc)
    elif DAMPING:
        gt = -2.0 * SQRT_5_6 * wp[k, W_BETA] * math.sqrt(kt * prm[P_MASS])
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
        wst[i, c0 + WS_DS] += d_
    ft = (-kt * xi[0] + ftd[0], -kt * xi[1] + ftd[1], -kt * xi[2] + ftd[2])
    q = cross(nrm, ft)
    tq = (-r * q[0], -r * q[1], -r * q[2])
    qd = cross(nrm, ftd)
    for d in range(3):
        wst[i, c0 + WS_XI + d] = xi[d]
        wst[i, c0 + WS_FT + d] = ftd[d]
        wst[i, c0 + WS_TT + d] = -r * qd[d]
    wst[i, c0 + WS_IN] = 1.0
    return ft, tq


@njit(cache=True, nogil=True, error_model="numpy")
def _wall_force(i, x, v, w, f, t, prm, kick, wst, wp):
    """Force and torque of all plane walls (rows of ``wp``, see walls.py) on grain i, as
    ((fx, fy, fz), (tx, ty, tz)).

    Each wall is a flat body of infinite radius and mass: R = r, m* = m. Its elastic energy
    U = (8/15) E* sqrt(r) delta^(5/2) is a function of the position (booked in energies()); its
    dashpots (LIGGGHTS form, as for grain pairs) are booked like the pair dashpots: the wall
    state keeps the damping forces of the last evaluation, whose work dt f_d . v_k is booked at
    the next evaluation. Called with f[i], t[i] still holding F_k, T_k and v[i], w[i] the
    half-step velocities when ``kick``.
    """
    r = prm[P_RADIUS]
    dt = prm[P_DT]
    hm = 0.5 * dt / prm[P_MASS]
    hI = 0.5 * dt / prm[P_INERTIA]
    fx = 0.0
    fy = 0.0
    fz = 0.0
    tx = 0.0
    ty = 0.0
    tz = 0.0
    for k in range(wp.shape[0]):
        c0 = k * WC
        a = int(wp[k, W_AXIS])
        side = wp[k, W_SIDE]
        nrm = (side if a == 0 else 0.0, side if a == 1 else 0.0, side if a == 2 else 0.0)
        delta = r - side * (x[i, a] - wp[k, W_POS])
        in_before = wst[i, c0 + WS_FD] != 0.0
        if WALL_FRICTION:
            in_before = in_before or wst[i, c0 + WS_IN] > 0.0
        if DAMPING and kick and in_before:
            # the damping forces of evaluation k acted in two half kicks: work dt f_d . v_k
            wkd = wst[i, c0 + WS_FD] * side * (v[i, a] - hm * f[i, a])
            if WALL_FRICTION:
                for d in range(3):
                    wkd += wst[i, c0 + WS_FT + d] * (v[i, d] - hm * f[i, d])
                    wkd += wst[i, c0 + WS_TT + d] * (w[i, d] - hI * t[i, d])
            wst[i, c0 + WS_DD] -= dt * wkd
        fn = 0.0
        fdn = 0.0
        if delta > 0.0:
            fn = hertz_force(delta, wp[k, W_ESTAR], r)
            if DAMPING:
                # velocity extrapolated to the force time (see the pair dashpot)
                vn = side * (v[i, a] + hm * f[i, a] if kick else v[i, a])
                s_n = 2.0 * wp[k, W_ESTAR] * math.sqrt(r * delta)
                eta = -2.0 * SQRT_5_6 * wp[k, W_BETA] * math.sqrt(s_n * prm[P_MASS])
                fdn = -eta * vn
                fn += fdn
            fx += fn * nrm[0]
            fy += fn * nrm[1]
            fz += fn * nrm[2]
        if DAMPING:
            wst[i, c0 + WS_FD] = fdn
        if WALL_FRICTION and (delta > 0.0 or wst[i, c0 + WS_IN] > 0.0):
            # (tested here: a call with this many array arguments costs ~0.1 us in reference
            # counting even when it returns at once)
            ft, tq = _wall_tangential(i, c0, nrm, delta, fn, x, v, w, f, t, prm, kick, wst,
                                      wp, k)
            fx += ft[0]
            fy += ft[1]
            fz += ft[2]
            tx += tq[0]
            ty += tq[1]
            tz += tq[2]
    return (fx, fy, fz), (tx, ty, tz)


@njit(cache=True, nogil=True, error_model="numpy")
def _wall_pending_damping(i, v, w, f, t, prm, wst, wp):
    """(dt/4) f_d . (v_(k-1/2) + v_k) summed over grain i's wall dashpots: the work of the one
    half kick the last damping forces have acted in so far (v holds v_k, f F_k)."""
    hm = 0.5 * prm[P_DT] / prm[P_MASS]
    hI = 0.5 * prm[P_DT] / prm[P_INERTIA]
    s_ = 0.0
    for k in range(wp.shape[0]):
        c0 = k * WC
        a = int(wp[k, W_AXIS])
        s_ += wst[i, c0 + WS_FD] * wp[k, W_SIDE] * (2.0 * v[i, a] - hm * f[i, a])
        if WALL_FRICTION:
            for d in range(3):
                s_ += wst[i, c0 + WS_FT + d] * (2.0 * v[i, d] - hm * f[i, d])
                s_ += wst[i, c0 + WS_TT + d] * (2.0 * w[i, d] - hI * t[i, d])
    return 0.25 * prm[P_DT] * s_


# ============================================================================ grain sums
@njit(cache=True, nogil=True, error_model="numpy")
def _reduce_block(b, x, v, w, f, t, slots, nslot, pint, pf, prm, kick, gstat, wst, wp):
    n = x.shape[0]
    lo = b * BLOCK
    hi = min(n, lo + BLOCK)
    m = prm[P_MASS]
    hm = 0.5 * prm[P_DT] / m
    hi_ = 0.5 * prm[P_DT] / prm[P_INERTIA]
    bad = -1
    for i in range(lo, hi):
        fx = 0.0
        fy = 0.0
        fz = 0.0
        tx = 0.0
        ty = 0.0
        tz = 0.0
        for k in range(nslot[i]):
            p = slots[i, k]
            if pint[p, 0] == i:
                fx += pf[p, C_F]
                fy += pf[p, C_F + 1]
                fz += pf[p, C_F + 2]
                if TORQUES:
                    tx += pf[p, C_TI]
                    ty += pf[p, C_TI + 1]
                    tz += pf[p, C_TI + 2]
            else:
                fx -= pf[p, C_F]
                fy -= pf[p, C_F + 1]
                fz -= pf[p, C_F + 2]
                if TORQUES:
                    tx += pf[p, C_TJ]
                    ty += pf[p, C_TJ + 1]
                    tz += pf[p, C_TJ + 2]
        if GRAVITY:
            fx += m * prm[P_GX]
            fy += m * prm[P_GY]
            fz += m * prm[P_GZ]
        if WALL:
            wf, wt = _wall_force(i, x, v, w, f, t, prm, kick, wst, wp)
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
            v[i, 0] += hm * fx
            v[i, 1] += hm * fy
            v[i, 2] += hm * fz
            if TORQUES:
                w[i, 0] += hi_ * tx
                w[i, 1] += hi_ * ty
                w[i, 2] += hi_ * tz
        s = (fx + fy + fz + tx + ty + tz + v[i, 0] + v[i, 1] + v[i, 2] + w[i, 0] + w[i, 1]
             + w[i, 2] + x[i, 0] + x[i, 1] + x[i, 2])
        if bad < 0 and not math.isfinite(s):
            bad = i
    gstat[b] = bad


@njit(cache=True, nogil=True, parallel=True, error_model="numpy")
def _reduce_par(x, v, w, f, t, slots, nslot, pint, pf, prm, kick, gstat, wst, wp):
    for b in prange(gstat.shape[0]):
        _reduce_block(np.int64(b), x, v, w, f, t, slots, nslot, pint, pf, prm, kick, gstat, wst,
                      wp)


@njit(cache=True, nogil=True, error_model="numpy")
def reduce_kick(x, v, w, f, t, slots, nslot, pint, pf, prm, kick, gstat, wst, wp):
    """Sum each grain's contacts (and gravity) into F, T; optionally the closing half kick.

    Returns the first grain index with a non-finite state, or -1.
    """
    if _parallel(x.shape[0], prm):
        _reduce_par(x, v, w, f, t, slots, nslot, pint, pf, prm, kick, gstat, wst, wp)
    else:
        for b in range(gstat.shape[0]):
            _reduce_block(b, x, v, w, f, t, slots, nslot, pint, pf, prm, kick, gstat, wst, wp)
    for b in range(gstat.shape[0]):
        if gstat[b] >= 0:
            return gstat[b]
    return -1


# ============================================================================ contact tables
@njit(cache=True, nogil=True, error_model="numpy")
def _in_contact(i, j, slots, nslot, pint):
    for k in range(nslot[i]):
        p = slots[i, k]
        if pint[p, 0] == j or pint[p, 1] == j:
            return True
    return False


@njit(cache=True, nogil=True, error_model="numpy")
def _count_block(b, x, nbr, nnbr, slots, nslot, pint, form2, counts):
    n = x.shape[0]
    lo = b * BLOCK
    hi = min(n, lo + BLOCK)
    c = 0
    for i in range(lo, hi):
        for q in range(nnbr[i]):
            j = nbr[i, q]
            dx = x[j, 0] - x[i, 0]
            dy = x[j, 1] - x[i, 1]
            dz = x[j, 2] - x[i, 2]
            d2 = dx * dx + dy * dy + dz * dz
            touching = d2 <= form2
            if HERTZ:
                touching = d2 < form2
            if touching and not _in_contact(i, j, slots, nslot, pint):
                c += 1
    counts[b] = c


@njit(cache=True, nogil=True, parallel=True, error_model="numpy")
def _count_par(x, nbr, nnbr, slots, nslot, pint, form2, counts):
    for b in prange(counts.shape[0]):
        _count_block(np.int64(b), x, nbr, nnbr, slots, nslot, pint, form2, counts)


@njit(cache=True, nogil=True, error_model="numpy")
def _grow_pairs(pint, pf, need):
    cap = pint.shape[0]
    new_cap = max(need, cap + cap // 2 + 1024)
    pint2 = np.zeros((new_cap, 3), np.int32)
    pf2 = np.zeros((new_cap, pf.shape[1]), np.float64)
    for p in range(cap):
        for c in range(3):
            pint2[p, c] = pint[p, c]
        for c in range(pf.shape[1]):
            pf2[p, c] = pf[p, c]
    return pint2, pf2


@njit(cache=True, nogil=True, error_model="numpy")
def _grow_slots(slots):
    n, k = slots.shape
    s2 = np.zeros((n, k + max(4, k // 2)), np.int32)
    for i in range(n):
        for c in range(k):
            s2[i, c] = slots[i, c]
    return s2


@njit(cache=True, nogil=True, error_model="numpy")
def add_contact(i, j, x, pint, pf, slots, nslot, cnt, dtot, prm):
    """Append contact (i, j), i < j, with fresh pointers; books the formation energy.

    Returns the (possibly reallocated) pint, pf, slots.
    """
    npair = cnt[K_NPAIR]
    if npair >= pint.shape[0]:
        pint, pf = _grow_pairs(pint, pf, npair + 1)
    if nslot[i] >= slots.shape[1] or nslot[j] >= slots.shape[1]:
        slots = _grow_slots(slots)
    p = npair
    pint[p, 0] = i
    pint[p, 1] = j
    pint[p, 2] = FLAG_NEW
    for c in range(pf.shape[1]):
        pf[p, c] = 0.0
    dx = x[j, 0] - x[i, 0]
    dy = x[j, 1] - x[i, 1]
    dz = x[j, 2] - x[i, 2]
    dist = math.sqrt(dx * dx + dy * dy + dz * dz)
    if POINTERS:
        inv = 1.0 / dist
        pf[p, C_N1] = dx * inv
        pf[p, C_N1 + 1] = dy * inv
        pf[p, C_N1 + 2] = dz * inv
        pf[p, C_N2] = -dx * inv
        pf[p, C_N2 + 1] = -dy * inv
        pf[p, C_N2 + 2] = -dz * inv
    slots[i, nslot[i]] = p
    nslot[i] += 1
    slots[j, nslot[j]] = p
    nslot[j] += 1
    cnt[K_NPAIR] = npair + 1
    cnt[K_FORMED] += 1
    return pint, pf, slots


@njit(cache=True, nogil=True, error_model="numpy")
def add_contacts(pairs, x, pint, pf, slots, nslot, cnt, prm):
    """Append the initial contacts ``pairs`` (M, 2), i < j; their stored energy is part of the
    initial state, so no formation energy is booked."""
    scratch = np.zeros(NCHAN)
    for q in range(pairs.shape[0]):
        pint, pf, slots = add_contact(pairs[q, 0], pairs[q, 1], x, pint, pf, slots, nslot, cnt,
                                      scratch, prm)
    return pint, pf, slots


@njit(cache=True, nogil=True, error_model="numpy")
def detect_new(x, nbr, nnbr, slots, nslot, pint, pf, cnt, dtot, prm, counts):
    """Make contacts for touching pairs of the neighbour list that are not yet in contact."""
    form = prm[P_FORM]
    form2 = form * form
    nb = counts.shape[0]
    if _parallel(x.shape[0], prm):
        _count_par(x, nbr, nnbr, slots, nslot, pint, form2, counts)
    else:
        for b in range(nb):
            _count_block(b, x, nbr, nnbr, slots, nslot, pint, form2, counts)
    for b in range(nb):
        if counts[b] == 0:
            continue
        lo = b * BLOCK
        hi = min(x.shape[0], lo + BLOCK)
        for i in range(lo, hi):
            for q in range(nnbr[i]):
                j = nbr[i, q]
                dx = x[j, 0] - x[i, 0]
                dy = x[j, 1] - x[i, 1]
                dz = x[j, 2] - x[i, 2]
                d2 = dx * dx + dy * dy + dz * dz
                touching = d2 <= form2
                if HERTZ:
                    touching = d2 < form2
                if touching and not _in_contact(i, j, slots, nslot, pint):
                    pint, pf, slots = add_contact(i, j, x, pint, pf, slots, nslot, cnt, dtot, prm)
    return pint, pf, slots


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
def _fold_dissipation(p, pf, dtot):
    dtot[D_BREAK] += pf[p, C_EBRK]
    dtot[D_FORM] += pf[p, C_DF]
    if ROLLING:
        dtot[D_ROLL] += pf[p, C_DR]
    if SLIDING:
        dtot[D_SLIDE] += pf[p, C_DS]
    if TWISTING:
        dtot[D_TWIST] += pf[p, C_DT]
    if DAMPING:
        dtot[D_DAMP] += pf[p, C_DD]


@njit(cache=True, nogil=True, error_model="numpy")
def remove_broken(pint, pf, slots, nslot, cnt, dtot, pstat):
    """Remove contacts flagged broken (highest index first, swap with last); fold their
    dissipation accumulators into the global totals."""
    npair = cnt[K_NPAIR]
    nb = _nblocks(npair)
    for b in range(nb - 1, -1, -1):
        if pstat[b, 0] == 0:
            continue
        lo = b * BLOCK
        hi = min(npair, lo + BLOCK)
        for p in range(hi - 1, lo - 1, -1):
            if pint[p, 2] != FLAG_BROKEN:
                continue
            _fold_dissipation(p, pf, dtot)
            i = pint[p, 0]
            j = pint[p, 1]
            _drop_slot(i, p, slots, nslot)
            _drop_slot(j, p, slots, nslot)
            last = cnt[K_NPAIR] - 1
            if p != last:
                li = pint[last, 0]
                lj = pint[last, 1]
                for c in range(3):
                    pint[p, c] = pint[last, c]
                for c in range(pf.shape[1]):
                    pf[p, c] = pf[last, c]
                _rename_slot(li, last, p, slots, nslot)
                _rename_slot(lj, last, p, slots, nslot)
            cnt[K_NPAIR] = last
            cnt[K_BROKEN] += 1


# ============================================================================ step loop
@njit(cache=True, nogil=True, error_model="numpy")
def compute_forces(x, v, w, f, t, slots, nslot, pint, pf, cnt, dtot, prm, init, moving, gstat_out,
                   wst, wp):
    """Forces/torques of the current state without moving anything.

    With ``init`` the damping bookkeeping is primed: the first evaluation's damping force acts
    in one half kick only, so the half kick that energies() counts as "already applied" is
    removed from the total here.
    """
    npair = cnt[K_NPAIR]
    pstat = np.zeros((_nblocks(npair) + 1, 2), np.int64)
    # ``moving`` is False here; it is passed in (not written as a literal) so that numba
    # compiles one version of the contact and grain loops for both the static and the
    # time-stepping call sites
    pair_forces(npair, x, v, w, f, t, pint, pf, prm, moving, pstat)
    gstat = np.zeros(_nblocks(x.shape[0]), np.int64)
    gstat_out[0] = reduce_kick(x, v, w, f, t, slots, nslot, pint, pf, prm, moving, gstat, wst,
                               wp)
    if WALL and DAMPING and init:
        # as for the pairs below: the first wall damping forces act in one half kick only
        for i in range(x.shape[0]):
            dtot[D_DAMP] += _wall_pending_damping(i, v, w, f, t, prm, wst, wp)
    if DAMPING and init:
        hm = 0.5 * prm[P_DT] / prm[P_MASS]
        for p in range(npair):
            i = pint[p, 0]
            j = pint[p, 1]
            hI = 0.5 * prm[P_DT] / prm[P_INERTIA]
            s_ = 0.0
            for d in range(3):
                s_ += pf[p, C_FD + d] * ((2.0 * v[i, d] - hm * f[i, d]) - (2.0 * v[j, d] - hm * f[j, d]))
                if HISTORY:
                    s_ -= pf[p, C_FT + d] * ((2.0 * v[i, d] - hm * f[i, d]) - (2.0 * v[j, d] - hm * f[j, d]))
                    s_ += pf[p, C_TT + d] * ((2.0 * w[i, d] - hI * t[i, d]) + (2.0 * w[j, d] - hI * t[j, d]))
            dtot[D_DAMP] += 0.25 * prm[P_DT] * s_


@njit(cache=True, nogil=True, error_model="numpy")
def advance(x, v, w, f, t, xref, slots, nslot, nbr, nnbr, pint, pf, cnt, dtot, prm,
            nsteps, status, moving, wst, wp):
    """Advance ``nsteps`` velocity-Verlet steps; stop early on a numerical problem.

    Returns the (possibly reallocated) tables (slots, nbr, pint, pf); ``status`` receives the
    code (params.ST_*), the offending grain/contact indices and the number of steps done.
    """
    n = x.shape[0]
    ngb = _nblocks(n)
    blkmax = np.zeros(ngb)
    blkbad = np.zeros(ngb, np.int64)
    gstat = np.zeros(ngb, np.int64)
    counts = np.zeros(ngb, np.int64)
    pstat = np.zeros((_nblocks(pint.shape[0]) + 1, 2), np.int64)
    half_skin2 = prm[P_HALF_SKIN2]
    status[S_CODE] = ST_OK
    status[S_INDEX] = -1
    status[S_INDEX2] = -1
    status[S_DONE] = 0
    for s in range(nsteps):
        most, bad = kick_drift(x, v, w, f, t, xref, blkmax, blkbad, prm)
        if bad >= 0:
            cnt[K_STEP] += 1
            status[S_DONE] = s + 1
            status[S_CODE] = ST_NAN
            status[S_INDEX] = bad
            return slots, nbr, pint, pf
        if most > half_skin2:
            nbr = build_half_list(x, prm[P_CUTOFF], nbr, nnbr, prm[P_PAR] > 0.0)
            for i in range(n):
                for d in range(3):
                    xref[i, d] = x[i, d]
            cnt[K_REBUILDS] += 1
        pint, pf, slots = detect_new(x, nbr, nnbr, slots, nslot, pint, pf, cnt, dtot, prm,
                                     counts)
        if pstat.shape[0] < _nblocks(pint.shape[0]) + 1:
            pstat = np.zeros((_nblocks(pint.shape[0]) + 1, 2), np.int64)
        npair = cnt[K_NPAIR]
        nbroken, ovl = pair_forces(npair, x, v, w, f, t, pint, pf, prm, moving, pstat)
        if nbroken > 0:
            remove_broken(pint, pf, slots, nslot, cnt, dtot, pstat)
        bad = reduce_kick(x, v, w, f, t, slots, nslot, pint, pf, prm, moving, gstat, wst, wp)
        cnt[K_STEP] += 1
        status[S_DONE] = s + 1
        if bad >= 0:
            status[S_CODE] = ST_NAN
            status[S_INDEX] = bad
            return slots, nbr, pint, pf
        if ovl >= 0:
            status[S_CODE] = ST_OVERLAP
            status[S_INDEX] = pint[ovl, 0]
            status[S_INDEX2] = pint[ovl, 1]
            return slots, nbr, pint, pf
    return slots, nbr, pint, pf


# ============================================================================ energies
@njit(cache=True, nogil=True, error_model="numpy")
def _energy_grain_block(b, x, v, w, f, t, prm, out, wst, wp):
    n = x.shape[0]
    lo = b * BLOCK
    hi = min(n, lo + BLOCK)
    m = prm[P_MASS]
    inertia = prm[P_INERTIA]
    r = prm[P_RADIUS]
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
            ug -= m * (prm[P_GX] * x[i, 0] + prm[P_GY] * x[i, 1] + prm[P_GZ] * x[i, 2])
        if WALL:
            for k in range(wp.shape[0]):
                c0 = k * WC
                a = int(wp[k, W_AXIS])
                delta = r - wp[k, W_SIDE] * (x[i, a] - wp[k, W_POS])
                uw += hertz_energy(delta, wp[k, W_ESTAR], r)
                if DAMPING:
                    dw += wst[i, c0 + WS_DD]
                if WALL_FRICTION:
                    ds += wst[i, c0 + WS_DS]
                    eb += wst[i, c0 + WS_EB]
                    if wst[i, c0 + WS_IN] > 0.0 and delta > 0.0:
                        x2 = (wst[i, c0 + WS_XI] ** 2 + wst[i, c0 + WS_XI + 1] ** 2
                              + wst[i, c0 + WS_XI + 2] ** 2)
                        us += 0.5 * 8.0 * wp[k, W_GSTAR] * math.sqrt(r * delta) * x2
            if DAMPING:
                # booked work plus the pending half kick of the last damping forces
                dw -= _wall_pending_damping(i, v, w, f, t, prm, wst, wp)
    out[b, 0] = kt
    out[b, 1] = kr
    out[b, 2] = ug
    out[b, 3] = uw
    out[b, 4] = dw
    out[b, 5] = us
    out[b, 6] = ds
    out[b, 7] = eb


@njit(cache=True, nogil=True, error_model="numpy")
def _energy_pair_block(b, npair, x, v, w, f, t, pint, pf, prm, out):
    lo = b * BLOCK
    hi = min(npair, lo + BLOCK)
    r = prm[P_RADIUS]
    red_r = prm[P_RED_R]
    dt = prm[P_DT]
    hm = 0.5 * dt / prm[P_MASS]
    hI = 0.5 * dt / prm[P_INERTIA]
    acc = np.zeros(9)
    for p in range(lo, hi):
        i = pint[p, 0]
        j = pint[p, 1]
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        dz = x[j, 2] - x[i, 2]
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        nc = (dx / dist, dy / dist, dz / dist)
        delta = 2.0 * r - dist
        acc[0] += _normal_energy(delta, prm)
        if POINTERS:
            n1 = _vec(pf, p, C_N1)
            n2 = _vec(pf, p, C_N2)
            if SLIDING:
                z, _wn = sliding_displacement(n1, n2, nc, r)
                acc[1] += 0.5 * prm[P_KS] * dot(z, z)
            if ROLLING:
                xi = rolling_displacement(n1, n2, red_r)
                acc[2] += 0.5 * prm[P_KR] * dot(xi, xi)
        if TWISTING:
            acc[3] += 0.5 * prm[P_KT] * pf[p, C_PHI] * pf[p, C_PHI]
        if HISTORY:
            if delta > 0.0:
                xi = _vec(pf, p, C_XI)
                acc[1] += 0.5 * 8.0 * prm[P_GSTAR] * math.sqrt(red_r * delta) * dot(xi, xi)
        if ROLLING:
            acc[4] += pf[p, C_DR]
        if SLIDING:
            acc[5] += pf[p, C_DS]
        if TWISTING:
            acc[6] += pf[p, C_DT]
        if DAMPING:
            acc[7] += pf[p, C_DD]
            # pending: the last damping force has acted in one half kick so far,
            # work (dt/4) f_d . (v_(k-1/2) + v_k) with v_(k-1/2) = v_k - h F_k
            s_ = 0.0
            for d in range(3):
                s_ += pf[p, C_FD + d] * ((2.0 * v[i, d] - hm * f[i, d]) - (2.0 * v[j, d] - hm * f[j, d]))
            if HISTORY:
                for d in range(3):
                    s_ -= pf[p, C_FT + d] * ((2.0 * v[i, d] - hm * f[i, d]) - (2.0 * v[j, d] - hm * f[j, d]))
                    s_ += pf[p, C_TT + d] * ((2.0 * w[i, d] - hI * t[i, d]) + (2.0 * w[j, d] - hI * t[j, d]))
            acc[7] -= 0.25 * dt * s_
        acc[8] += pf[p, C_DF]
        if pint[p, 2] == FLAG_FRESH:
            # pending: kinetic work of the formation step's half kick
            acc[8] -= 0.25 * dt * _kick_work(p, i, j, v, w, f, t, pf, hm, hI, 1.0)
    for c in range(9):
        out[b, c] = acc[c]


@njit(cache=True, nogil=True, error_model="numpy")
def energies(x, v, w, f, t, pint, pf, cnt, dtot, prm, wst, wp):
    """Energy bookkeeping of the synchronised state [J]: array of
    (K_trans, K_rot, U_gravity, U_normal, U_sliding, U_rolling, U_twisting,
     D_breaking, D_formation, D_rolling, D_sliding, D_twisting, D_damping)."""
    npair = cnt[K_NPAIR]
    og = np.zeros((_nblocks(x.shape[0]), 8))
    op = np.zeros((_nblocks(npair), 9))
    # serial: energies are evaluated every energy_check_every steps only
    for b in range(og.shape[0]):
        _energy_grain_block(b, x, v, w, f, t, prm, og, wst, wp)
    for b in range(op.shape[0]):
        _energy_pair_block(b, npair, x, v, w, f, t, pint, pf, prm, op)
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
def call(mode, nsteps, x, v, w, f, t, xref, slots, nslot, nbr, nnbr, pint, pf, cnt, dtot, prm,
         status, pairs, eout, wst, wp):
    """The one compiled entry point of an effect set (a single entry point means the whole
    call tree is compiled and optimised once, not once per Python-facing function).

    Returns the possibly reallocated tables (slots, nbr, pint, pf).
    """
    moving = mode == MODE_RUN          # a runtime bool (see compute_forces)
    if moving:
        return advance(x, v, w, f, t, xref, slots, nslot, nbr, nnbr, pint, pf, cnt, dtot, prm,
                       nsteps, status, moving, wst, wp)
    if mode == MODE_INIT:
        pint, pf, slots = add_contacts(pairs, x, pint, pf, slots, nslot, cnt, prm)
    if mode == MODE_ENERGIES:
        e = energies(x, v, w, f, t, pint, pf, cnt, dtot, prm, wst, wp)
        for c in range(e.shape[0]):
            eout[c] = e[c]
        return slots, nbr, pint, pf
    gs = np.zeros(1, np.int64)
    compute_forces(x, v, w, f, t, slots, nslot, pint, pf, cnt, dtot, prm, mode == MODE_INIT,
                   moving, gs, wst, wp)
    status[S_CODE] = ST_OK if gs[0] < 0 else ST_NAN
    status[S_INDEX] = gs[0]
    return slots, nbr, pint, pf
