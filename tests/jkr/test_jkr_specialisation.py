"""Compile-time specialisation per effect set."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np

from jkr_kernel import Effects, Simulation
from jkr_kernel.codegen import generated_source, kernel_for


def test_one_compiled_kernel_per_effect_set(ice):
    full = Effects().kernel_key(ice, gravity=False)
    none = Effects.normal_only().kernel_key(ice, gravity=False)
    assert full != none
    kf, kn = kernel_for(full), kernel_for(none)
    assert kf is kernel_for(full)                 # cached per set
    assert kf is not kn and kf.advance is not kn.advance and kf._pair_block is not kn._pair_block
    assert kf.ROLLING and not kn.ROLLING and not kn.SLIDING and not kn.TWISTING
    src = generated_source(none)
    assert "ROLLING = False" in src and "POINTERS = False" in src


def test_disabled_effects_have_no_storage(ice):
    r = ice.radius
    x = np.array([[0.0, 0.0, 0.0], [2 * r, 0.0, 0.0]])
    s_none = Simulation(x, None, None, ice, Effects.normal_only(), dt=0.01 * ice.jkr_time)
    s_full = Simulation(x, None, None, ice, Effects(), dt=0.01 * ice.jkr_time)
    assert set(s_none.layout) == {"F", "Y", "EBRK", "DF", "NC"}
    assert s_none._contact_state.shape[1] == 6 and s_none._t.size == 0
    assert {"N1", "N2", "PHI", "DR", "DS", "DT", "TI", "TJ"} <= set(s_full.layout)
    s_roll = Simulation(x, None, None, ice, Effects(sliding=False, twisting=False),
                        dt=0.01 * ice.jkr_time)
    assert "DS" not in s_roll.layout and "PHI" not in s_roll.layout and "DR" in s_roll.layout
    s_none.run(10)
    assert s_none.energies()["stored_rolling"] == 0.0


def test_disabled_code_is_never_compiled(tmp_path):
    # In a fresh process with empty caches, compile the contact kernel of a no-tangential set:
    # numba prunes the disabled branches before typing, so the rolling/sliding helpers are never
    # compiled. A rolling-only set then compiles the rolling helper but still not the sliding one.
    code = textwrap.dedent("""
        import json, numpy as np
        from jkr_kernel import Material, Effects, params as P
        from jkr_kernel.codegen import kernel_for
        from jkr_kernel import tangential as tg, contact_jkr as cj
        m = Material.ice()
        out = {}
        for name, eff in (("none", Effects.normal_only()),
                          ("roll", Effects(sliding=False, twisting=False))):
            spec = eff.kernel_key(m, gravity=False)
            k = kernel_for(spec)
            nc = spec.layout()["NC"]
            x = np.array([[0.0, 0, 0], [2e-7, 0, 0]]); z = np.zeros((2, 3))
            pint = np.array([[0, 1, 0]], np.int32); pf = np.zeros((1, nc))
            prm = np.zeros(P.NPARAM); prm[P.P_RADIUS] = 1e-7; prm[P.P_DELTA0] = 1e-9
            prm[P.P_DELTAC] = 8e-10; prm[P.P_FC] = 1e-8; prm[P.P_MASS] = 1e-18
            prm[P.P_INERTIA] = 1e-32; prm[P.P_RED_R] = 5e-8; prm[P.P_MAX_OVERLAP] = 1e-8
            prm[P.P_XIR2] = 1.0; prm[P.P_XIS2] = 1.0
            k._pair_block(0, 1, x, z, z, z, z, pint, pf, np.zeros((1, k.PF_COLS)), prm, False,
                          np.zeros((1, 2), np.int64))
            out[name] = {"rolling": len(tg.rolling_torques.signatures),
                         "sliding": len(tg.sliding_force_torques.signatures),
                         "jkr": len(cj.jkr_force_y.signatures)}
        print(json.dumps(out))
    """)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "nb"),
               JKR_KERNEL_CACHE_DIR=str(tmp_path / "gen"))
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         cwd=os.path.dirname(os.path.dirname(os.path.dirname(__file__))),
                         timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert out["none"] == {"rolling": 0, "sliding": 0, "jkr": 1}
    assert out["roll"]["rolling"] == 1 and out["roll"]["sliding"] == 0
