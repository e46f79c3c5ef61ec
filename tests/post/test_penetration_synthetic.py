"""The penetration post-processor on a synthetic trajectory with a known drag law.

A sphere falls under gravity onto a "bed" surface at z = 0 and, below it, feels the contact force
F_c = -(1/2 C_D rho_t S v^2 + b v + c) v/|v| (integrated with RK4 at a fine step). Its record
(``projectile.txt``: step, position, velocity, total force m g + F_c) goes through
``analyse_penetration`` exactly as a LIGGGHTS record would: gravity subtraction, first contact,
the fit window and the drag fit must give back C_D, b and c (exact data: to round-off), the fit
window must start fit_from_depth radii below first contact, and the plot must show it.
"""
from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from figures import saved_figures
from orchestrator.post.penetration import FIT_MIN_SPEED_FRACTION, analyse_penetration

RADIUS, DENSITY, SPEED = 4e-3, 7800.0, 4.0        # steel sphere, impact speed (m/s)
GRAIN_DENSITY, SOLID_FRACTION = 2650.0, 0.6
RHO_T = GRAIN_DENSITY * SOLID_FRACTION
AREA = math.pi * RADIUS**2
C_D, B, C = 1.3, 0.4, 0.02                        # -, N s/m, N
G = 9.81
MASS = 4.0 / 3.0 * math.pi * RADIUS**3 * DENSITY
DT = 2e-6                                         # s per record (every step recorded)


#: A stray grain above the bed: a brief push while the sphere passes 3.0-2.95 mm above the
#: surface (0.0125 R of travel, then 3 mm = 0.74 R of free flight), as met by a real 70 m/s
#: impact.
STRAY = (3.0e-3, 2.95e-3, np.array([0.05, 0.0, 0.5]))


def _contact_force(z: float, v: np.ndarray, stray: bool = False) -> np.ndarray:
    speed = float(np.linalg.norm(v))
    if stray and STRAY[1] < z < STRAY[0]:
        return STRAY[2].copy()
    if z >= 0.0 or speed == 0.0:
        return np.zeros(3)
    return -(0.5 * C_D * RHO_T * AREA * speed**2 + B * speed + C) * v / speed


def _trajectory(n_steps: int, stray: bool = False) -> np.ndarray:
    """Rows step, x, y, z, vx, vy, vz, fx, fy, fz (total force) of the falling sphere, RK4
    (``stray``: from 5 mm above the surface, past a stray grain)."""
    g = np.array([0.0, 0.0, -G])
    x = np.array([0.0, 0.0, 5e-3 if stray else 2e-4])   # 0.2 mm above the surface
    v = np.array([0.3, 0.0, -SPEED])               # slightly oblique

    def acc(xx, vv):
        return g + _contact_force(xx[2], vv, stray) / MASS

    rows = []
    for k in range(n_steps):
        f = MASS * g + _contact_force(x[2], v, stray)
        rows.append([k, *x, *v, *f])
        k1x, k1v = v, acc(x, v)
        k2x, k2v = v + 0.5 * DT * k1v, acc(x + 0.5 * DT * k1x, v + 0.5 * DT * k1v)
        k3x, k3v = v + 0.5 * DT * k2v, acc(x + 0.5 * DT * k2x, v + 0.5 * DT * k2v)
        k4x, k4v = v + DT * k3v, acc(x + DT * k3x, v + DT * k3v)
        x = x + DT / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
        v = v + DT / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return np.array(rows)


def _bed(tmp_path):
    bed = tmp_path / "bed"
    bed.mkdir()
    (bed / "result.json").write_text(json.dumps({"metrics": {"solid_fraction": SOLID_FRACTION}}))
    r = 1e-3
    m = 4.0 / 3.0 * math.pi * r**3 * GRAIN_DENSITY
    (bed / "final.dump").write_text(
        "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp pp\n"
        "0 1\n0 1\n0 1\nITEM: ATOMS id type x y z radius mass\n"
        f"1 1 0.5 0.5 0.5 {r!r} {m!r}\n")
    return bed


def _scene(fit_from_depth: float = 0.5):
    return SimpleNamespace(
        projectile=SimpleNamespace(radius=RADIUS, speed=SPEED),
        gravity=SimpleNamespace(direction=[0.0, 0.0, -1.0], magnitude=G),
        has=lambda effect: effect == "gravity",
        penetration=SimpleNamespace(fit_from_depth=fit_from_depth), seed=1)


def test_drag_law_of_a_synthetic_trajectory_is_recovered(tmp_path):
    case = tmp_path / "case"
    case.mkdir()
    rows = _trajectory(12000)                      # 24 ms: the sphere slows to ~0
    np.savetxt(case / "projectile.txt", rows, header="step x y z vx vy vz fx fy fz")
    with saved_figures() as figs:
        m = analyse_penetration(case, _bed(tmp_path), _scene(), SimpleNamespace(projectile=SimpleNamespace(mass=MASS)), DT)
    assert m["bulk_density_kg_m3"] == pytest.approx(RHO_T, rel=1e-12, abs=0)
    assert m["cross_section_m2"] == pytest.approx(AREA, rel=1e-12, abs=0)
    # exact data: the least-squares fit returns the law to round-off, measured 7e-15 (the
    # three basis columns are nearly collinear over 0.4-3.4 m/s, which may cost digits: 1e-10)
    assert m["drag_coefficient"] == pytest.approx(C_D, rel=1e-10, abs=0)
    assert m["linear_coefficient_N_s_per_m"] == pytest.approx(B, rel=1e-10, abs=0)
    assert m["constant_force_N"] == pytest.approx(C, rel=1e-10, abs=0)
    # first contact: the first record below the surface; the depth is measured from there
    z = rows[:, 3]
    first = int(np.argmax(z < 0.0))
    assert m["contact_speed_m_s"] == pytest.approx(float(np.linalg.norm(rows[first, 4:7])),
                                                   rel=1e-12, abs=0)
    assert m["max_depth_m"] == pytest.approx(z[first] - z.min(), rel=1e-12, abs=0)
    # the window: from 0.5 radii below first contact while faster than 10 % of the impact speed
    series = json.loads((case / "penetration.json").read_text())
    depth, speed = np.array(series["depth_m"]), np.array(series["speed_m_s"])
    sel = np.array(series["in_fit"], bool)
    assert depth[sel].min() >= 0.5 * RADIUS and speed[sel].min() > FIT_MIN_SPEED_FRACTION * SPEED
    expect = (np.arange(len(depth)) >= first) & (depth >= 0.5 * RADIUS) \
        & (speed > FIT_MIN_SPEED_FRACTION * SPEED)
    assert np.array_equal(sel, expect) and m["samples_in_fit"] == int(expect.sum())
    # the drag of every record in the window is the law (gravity removed, sign against v)
    law = 0.5 * C_D * RHO_T * AREA * speed**2 + B * speed + C
    np.testing.assert_allclose(np.array(series["drag_N"])[sel], law[sel], rtol=1e-12, atol=0)
    _check_drag_figure(figs["drag.png"], m)


def _check_drag_figure(fig, m) -> None:
    """drag.png: drag against speed (in-fit and outside samples, the fit, three reference
    curves) and depth against time."""
    left, right = fig
    assert (left["xlabel"], left["ylabel"]) == ("speed (m/s)", "drag force (N)")
    assert (right["xlabel"], right["ylabel"]) == ("time (ms)", "depth below first contact (mm)")
    labels = [ln[0] for ln in left["lines"]]
    assert labels[:2] == ["DEM (in fit)", "DEM (outside fit)"]
    assert len(left["lines"][0][1]) == m["samples_in_fit"]
    fit = left["lines"][2]
    assert fit[0].startswith(f"fit: C_D = {m['drag_coefficient']:.2f}")
    np.testing.assert_allclose(fit[2], 0.5 * C_D * RHO_T * AREA * fit[1]**2 + B * fit[1] + C,
                               rtol=1e-6, atol=0)
    assert [lab.split("C_D = ")[1] for lab in labels[3:]] == ["0.5", "1", "2"]
    assert len(right["lines"]) == 1


def test_a_stray_grain_above_the_bed_is_not_first_contact(tmp_path):
    """A brief contact followed by free flight (a loose grain met 3 mm above the surface) does
    not start the depth scale: first contact is where the sustained contact begins, so the
    depth and the fit window are those of the bed (measured before the rule: the first touch
    started the depth 3 mm high and the window 3 mm early)."""
    case = tmp_path / "case"
    case.mkdir()
    rows = _trajectory(14000, stray=True)
    np.savetxt(case / "projectile.txt", rows, header="step x y z vx vy vz fx fy fz")
    m = analyse_penetration(case, _bed(tmp_path), _scene(),
                            SimpleNamespace(projectile=SimpleNamespace(mass=MASS)), DT)
    z = rows[:, 3]
    touched = int(np.argmax((z < STRAY[0]) & (z > STRAY[1])))
    first = int(np.argmax(z < 0.0))
    assert touched < first                      # the stray contact came first
    assert m["contact_speed_m_s"] == pytest.approx(float(np.linalg.norm(rows[first, 4:7])),
                                                   rel=1e-12, abs=0)
    assert m["max_depth_m"] == pytest.approx(z[first] - z.min(), rel=1e-12, abs=0)
    assert m["drag_coefficient"] == pytest.approx(C_D, rel=1e-10, abs=0)


def test_first_bed_contact_rules():
    from orchestrator.post.penetration import first_bed_contact

    z = -np.arange(40) * 1e-4 * 3                      # 0.3 mm per record, R = 10 mm
    pos = np.column_stack([np.zeros(40), np.zeros(40), z])
    on = np.zeros(40, bool)
    on[3:5] = True                                     # 0.3 mm, then 4.5 mm free: a stray grain
    on[20:] = True                                     # 5.7 mm: the bed
    assert first_bed_contact(on, pos, 0.01) == 20
    on[10] = True                                      # another stray touch
    assert first_bed_contact(on, pos, 0.01) == 20
    on[5:20] = True                                    # contact throughout: from record 3
    assert first_bed_contact(on, pos, 0.01) == 3
    flicker = np.zeros(40, bool)
    flicker[5:] = True
    flicker[8] = False                                 # a one-record gap (0.6 mm < 2 mm)
    assert first_bed_contact(flicker, pos, 0.01) == 5
    short = np.zeros(40, bool)
    short[30:33] = True                                # 0.6 mm, nothing lasts 1 mm: the first touch
    assert first_bed_contact(short, pos, 0.01) == 30
    rough = np.zeros(40, bool)
    rough[2:4] = True                                  # a grain on top of the surface layer,
    rough[8:] = True                                   # then 1.2 mm (< 2 mm) to the layer
    assert first_bed_contact(rough, pos, 0.01) == 2
    # a periodic jump in x within the contact is no travel
    pos[25:, 0] = 0.06
    assert first_bed_contact(on, pos, 0.01) == 3
