"""The modal wall model's case keys: acoustic.wall_support and acoustic.modal_f_max reach the mode
solve, and a support, mode limit or wall the section mesh cannot take is refused naming its key."""

from __future__ import annotations

import math

import pytest

from acoustic.cup_modes import SUPPORTS
from coupling.case.errors import CaseError
from coupling.case.resolve import (MAX_SECTION_ELEMENTS, modal_resolved_frequency, section_elements)
from coupling.case.schema import WALL_SUPPORTS

from test_cli_check import QUICKSTART, assert_bad_case, graindamp
from test_sound import impact_case

MODAL = (("wall_model", "modal"),)


def test_supports_copy_the_mode_solvers():
    assert WALL_SUPPORTS == SUPPORTS


def test_unknown_support_exits_2_naming_the_key():
    proc = graindamp("check", QUICKSTART, "--set", "acoustic.wall_model=modal",
                     "--set", "acoustic.wall_support=bolted")
    assert_bad_case(proc, "acoustic.wall_support", "bolted", "clamped", "free")


def test_check_prints_the_support_the_mode_limit_and_the_estimated_mode_count():
    from coupling.case.resolve import estimated_cup_modes

    proc = graindamp("check", QUICKSTART, "--set", "acoustic.wall_model=modal", "--set", "acoustic.wall_support=free",
                     "--set", "acoustic.modal_f_max=15000")
    assert proc.returncode == 0, proc.stderr
    paper = impact_case(lid=True, container=(72e-3, 37.5e-3, 5e-3), acoustic=MODAL)
    n = estimated_cup_modes(paper.wall_material, 36e-3, 37.5e-3, 5e-3, True, 15e3)
    assert f"wall model modal (free, modes to 15000 Hz: about {n:.0f} by the plate estimate)" in proc.stdout


def test_mode_limit_stops_where_the_bending_half_wavelength_spans_four_elements():
    """At the limit the Kirchhoff bending wavenumber k⁴ = ρtω²/D (computed here from E, ν, ρ, t)
    makes the half wavelength π/k exactly four t/2 elements; 1 Hz above it is refused, at it the
    case resolves."""
    paper = impact_case(lid=True, container=(72e-3, 37.5e-3, 5e-3), acoustic=MODAL)
    wm, t = paper.wall_material, 5e-3
    f = modal_resolved_frequency(wm, t)
    D = wm.youngs_modulus * t**3 / (12 * (1 - wm.poisson_ratio**2))
    k = (wm.density * t * (2 * math.pi * f) ** 2 / D) ** 0.25
    assert math.pi / k == pytest.approx(4 * t / 2, rel=1e-12)
    assert 20e3 < f < 30e3  # the default 20 kHz is resolved on the paper's cup
    ok = impact_case(lid=True, container=(72e-3, 37.5e-3, 5e-3), acoustic=MODAL + (("modal_f_max", f),))
    assert ok.acoustic.modal_f_max == f
    with pytest.raises(CaseError, match=r"acoustic\.modal_f_max") as err:
        impact_case(lid=True, container=(72e-3, 37.5e-3, 5e-3), acoustic=MODAL + (("modal_f_max", f + 1),))
    assert f"must be in (0, {f:.6g}] Hz" in str(err.value) and "half bending wavelength" in str(err.value)


def test_a_wall_too_thin_for_the_section_mesh_is_refused():
    """A 15 µm wall in a 72 mm cup makes a t/2 section mesh of more than the allowed elements
    (the count the mesh builder would make, checked on the paper's cup); the error names
    container.wall_thickness and the thinnest wall allowed, at a mode limit low enough that the
    mode count does not refuse it first."""
    from acoustic.cup_modes import Cup, cup_section

    for lid in (True, False):
        assert section_elements(36e-3, 37.5e-3, 5e-3, lid) == cup_section(Cup(36e-3, 37.5e-3, 5e-3, lid), 2.5e-3).t.shape[1]
    t = 15e-6
    assert section_elements(36e-3, 37.5e-3, t, True) > MAX_SECTION_ELEMENTS
    with pytest.raises(CaseError, match=r"container\.wall_thickness") as err:
        impact_case(lid=True, container=(72e-3, 37.5e-3, t), acoustic=MODAL + (("modal_f_max", 50.0),))
    assert "section mesh" in str(err.value) and f"at most {MAX_SECTION_ELEMENTS}" in str(err.value)


def test_mode_count_refusal_reads_the_mode_limit():
    """The paper's cup at 20 kHz is accepted; at 200 kHz the mode count estimate is ten times as
    many, past the limit, if the mesh resolved it (a 1 mm wall resolves 123 kHz; 0.5 mm beyond)."""
    with pytest.raises(CaseError, match=r"acoustic\.wall_model") as err:
        impact_case(lid=True, container=(72e-3, 37.5e-3, 0.5e-3), acoustic=MODAL + (("modal_f_max", 200e3),))
    assert "below 200000 Hz (acoustic.modal_f_max)" in str(err.value)


def test_support_and_mode_limit_reach_the_solve(tmp_path, monkeypatch):
    """A free small cup to 12 kHz: the solve is the free one (six rigid modes excluded), every mode
    below the limit, cached under its own key beside the clamped one."""
    from coupling.stages.sound_modal import case_cup_modes

    monkeypatch.setenv("GRAINDAMP_CACHE", str(tmp_path))
    container = (24.0e-3, 12.0e-3, 3.0e-3)
    free = case_cup_modes(impact_case(lid=True, container=container,
                                      acoustic=MODAL + (("wall_support", "free"), ("modal_f_max", 12e3))))
    assert free.support == "free" and free.rigid_modes == 6 and free.f_max == 12e3
    assert free.frequency.size > 0 and free.frequency.max() < 12e3
    clamped = case_cup_modes(impact_case(lid=True, container=container, acoustic=MODAL + (("modal_f_max", 12e3),)))
    assert clamped.support == "clamped" and clamped.rigid_modes == 0
    assert len(list((tmp_path / "cup_modes").glob("*.npz"))) == 2
