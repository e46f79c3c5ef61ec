"""The ``jkr-pair`` cross-check (the kernel's load-controlled JKR contact against LAMMPS'
GRANULAR ``jkr``) and the scene language's ``contact.breaking``.

The LAMMPS runs need the ``lammps`` module (pip ``lammps`` + ``mpich``, the ``test`` extra);
where it is missing those tests are skipped and the case reports why.
"""
from __future__ import annotations

import math

import pytest
from click.testing import CliRunner

from jkr_kernel import Material
from orchestrator import crosscheck
from orchestrator.cli import cli
from orchestrator.crosscheck import JkrPairCase, case_names, format_rows
from orchestrator.crosscheck.head_on import kernel_head_on, lammps_head_on, lammps_problem
from orchestrator.crosscheck.jkr_pair import jkr_pair_rows
from orchestrator.engines.kernel_setup import kernel_effects
from orchestrator.errors import SceneError
from orchestrator.plan import make_plan
from orchestrator.scene import load_scene

LAMMPS = lammps_problem()
needs_lammps = pytest.mark.skipif(LAMMPS is not None, reason=f"jkr-pair: {LAMMPS}")


def test_breaking_is_a_jkr_field_of_the_contact_table():
    sc = load_scene("dust-sticking", ["contact.breaking=load"])
    assert kernel_effects(make_plan(sc, "jkr")).breaking == "load"
    assert kernel_effects(make_plan(load_scene("dust-sticking"), "jkr")).breaking == "displacement"
    with pytest.raises(SceneError) as err:
        load_scene("pair-quartz", ["contact.breaking=load"])
    assert [p[0] for p in err.value.problems] == ["contact.breaking"]
    with pytest.raises(SceneError) as err:
        load_scene("dust-sticking", ["contact.breaking=force"])
    assert err.value.problems[0][0] == "contact.breaking"


def test_the_case_is_listed_and_skipped_with_its_reason_without_lammps(monkeypatch, tmp_path):
    assert "jkr-pair" in case_names() and case_names()[-2:] == ["pile-300", "pile-1000"]
    monkeypatch.setattr(crosscheck, "skip_reason",
                        lambda: "the Python module 'lammps' cannot be imported (test)")
    skipped: list[str] = []
    assert crosscheck.run_crosscheck(tmp_path, ["jkr-pair"], skipped=skipped) == []
    assert skipped == ["jkr-pair: skipped: the Python module 'lammps' cannot be imported (test)"]
    out = CliRunner().invoke(cli, ["crosscheck", "--out", str(tmp_path), "--case", "jkr-pair"])
    assert out.exit_code == 0 and "jkr-pair: skipped: the Python module 'lammps'" in out.output


def test_a_missing_lammps_module_is_named_with_the_remedy(monkeypatch):
    from orchestrator.crosscheck import head_on

    def missing():
        raise ImportError("No module named 'lammps'")

    monkeypatch.setattr(head_on, "_lammps", missing)
    reason = crosscheck.skip_reason()
    assert "cannot be imported" in reason and "pip install lammps mpich" in reason


@needs_lammps
def test_one_collision_is_the_same_on_both_codes():
    ice = Material.ice()
    # same scheme, same dt, same initial state: the codes differ by round-off (measured 1e-14)
    v = 1.5 * math.sqrt(2 * ice.e_cycle_load / ice.reduced_mass)
    dt = 0.02 * ice.jkr_time
    lam = lammps_head_on(ice, v, dt, 20_000)
    ker = kernel_head_on(ice, v, dt, 20_000)
    assert not lam.stuck and not ker.stuck and lam.steps == ker.steps
    assert ker.v_out == pytest.approx(lam.v_out, rel=1e-10, abs=0)
    assert ker.contact_time_s == pytest.approx(lam.contact_time_s, rel=1e-10, abs=0)
    # below the load rule's threshold both stick
    below = 0.95 * v / 1.5
    assert lammps_head_on(ice, below, dt, 20_000).stuck and kernel_head_on(ice, below, dt,
                                                                           20_000).stuck


@needs_lammps
def test_jkr_pair_case_on_ice(tmp_path):
    rows = jkr_pair_rows(JkrPairCase(materials=("ice",)), tmp_path)
    print("\n" + format_rows(rows))
    assert [r.observable for r in rows] == [
        "ice v_stick load (m/s)", "ice v_out 1.5x (m/s)", "ice t_contact 1.5x (s)",
        "ice v_out 2x (m/s)", "ice t_contact 2x (s)", "ice v_stick load (m/s)",
        "ice v_stick displacement (m/s)"]
    assert all(r.ok for r in rows), format_rows(rows)
    by = {(r.observable, r.reference): r for r in rows}
    # the two conventions: 4.18 m/s (load, LAMMPS' rule) and 5.95 m/s (displacement, Wada's)
    assert by[("ice v_stick load (m/s)", "LAMMPS")].liggghts == pytest.approx(4.1846, abs=1e-3)
    assert by[("ice v_stick displacement (m/s)", "energy balance")].kernel == pytest.approx(
        5.9545, abs=1e-3)
    # the kernel's search left its run directories (a second call reuses them)
    assert len(list(tmp_path.glob("crosscheck-jkr-pair-ice-*/*/result.json"))) == 2
