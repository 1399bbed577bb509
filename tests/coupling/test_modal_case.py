"""The modal wall model's case keys: acoustic.wall_support and acoustic.modal_f_max reach the mode
solve, and a support, mode limit or wall the section mesh cannot take is refused naming its key."""

from __future__ import annotations

import math

import numpy as np
import pytest

from acoustic import wall_mesh
from acoustic.cup_modes import SUPPORTS
from coupling.case.errors import CaseError
from coupling.case.resolve import (MAX_MODAL_MODES, MAX_SECTION_ELEMENTS, MODAL_MAX_DIVISIONS, estimated_cup_modes,
                                   modal_resolved_frequency, modal_section_divisions, section_elements)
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


def test_a_mode_limit_beyond_the_finest_mesh_exits_2_naming_the_key():
    """The quickstart's cup (the paper's, 5 mm PMMA) resolves 98.2 kHz on its finest mesh (t/4):
    100 kHz is refused before any compute, in one line naming the key, value and range."""
    proc = graindamp("check", QUICKSTART, "--set", "acoustic.wall_model=modal",
                     "--set", "acoustic.modal_f_max=100000")
    assert_bad_case(proc, "acoustic.modal_f_max", "100000", "must be in (0, 98190.3] Hz", "t/4")


def test_check_prints_the_support_the_mode_limit_and_the_estimated_mode_count():
    from coupling.case.resolve import estimated_cup_modes

    proc = graindamp("check", QUICKSTART, "--set", "acoustic.wall_model=modal", "--set", "acoustic.wall_support=free",
                     "--set", "acoustic.modal_f_max=15000")
    assert proc.returncode == 0, proc.stderr
    paper = impact_case(lid=True, container=(72e-3, 37.5e-3, 5e-3), acoustic=MODAL)
    n = estimated_cup_modes(paper.wall_material, 36e-3, 37.5e-3, 5e-3, True, 15e3)
    assert f"wall model modal (free, modes to 15000 Hz: about {n:.0f} by the plate estimate)" in proc.stdout


def test_mode_limit_stops_where_the_bending_half_wavelength_spans_four_elements_of_the_finest_mesh():
    """At the limit the Kirchhoff bending wavenumber k⁴ = ρtω²/D (computed here from E, ν, ρ, t)
    makes the half wavelength π/k exactly four elements of the finest section mesh, t/4; 1 Hz
    above it is refused naming acoustic.modal_f_max, at it the case resolves. A small cup (16 mm
    × 8 mm, 3 mm PMMA), so that the mode count does not refuse it first."""
    cup = (16e-3, 8e-3, 3e-3)
    small = impact_case(lid=True, container=cup, acoustic=MODAL)
    wm, t = small.wall_material, cup[2]
    f = modal_resolved_frequency(wm, t)
    D = wm.youngs_modulus * t**3 / (12 * (1 - wm.poisson_ratio**2))
    k = (wm.density * t * (2 * math.pi * f) ** 2 / D) ** 0.25
    assert MODAL_MAX_DIVISIONS == 4 and math.pi / k == pytest.approx(4 * t / 4, rel=1e-12)
    assert estimated_cup_modes(wm, 8e-3, 8e-3, t, True, f) < MAX_MODAL_MODES
    ok = impact_case(lid=True, container=cup, acoustic=MODAL + (("modal_f_max", f),))
    assert ok.acoustic.modal_f_max == f
    with pytest.raises(CaseError, match=r"acoustic\.modal_f_max") as err:
        impact_case(lid=True, container=cup, acoustic=MODAL + (("modal_f_max", f + 1),))
    assert f"must be in (0, {f:.6g}] Hz" in str(err.value) and "half bending wavelength" in str(err.value)


def test_the_papers_cup_takes_modes_to_the_top_band_edge_on_a_finer_mesh():
    """The paper's cup: t/2 resolves 24.5 kHz (the default 20 kHz), t/3 55 kHz, so modal_f_max =
    50 kHz (the default top band edge) resolves on t/3, the mesh the mode solve picks (both take
    acoustic.wall_mesh's rule; its two forms, the divisions a frequency needs and the frequency a
    division count resolves, invert each other); the estimate (863 modes; 987 solved,
    docs/cup_modes.md) is within the mode count bound."""
    from acoustic import cup_modes

    paper = impact_case(lid=True, container=(72e-3, 37.5e-3, 5e-3), acoustic=MODAL + (("modal_f_max", 50e3),))
    wm, t = paper.wall_material, 5e-3
    assert paper.acoustic.modal_f_max == 50e3 and max(paper.acoustic.band_edges) == 50e3
    assert 24e3 < modal_resolved_frequency(wm, t, 2) < 25e3 < 50e3 < modal_resolved_frequency(wm, t, 3) < 56e3
    assert modal_section_divisions(wm, t, 20e3) == 2 and modal_section_divisions(wm, t, 50e3) == 3
    assert cup_modes.section_divisions is wall_mesh.section_divisions  # the solver's rule is the resolver's
    for m in range(2, MODAL_MAX_DIVISIONS + 1):
        f_m = modal_resolved_frequency(wm, t, m)
        assert modal_section_divisions(wm, t, f_m * (1 - 1e-6)) == m
        assert modal_section_divisions(wm, t, f_m * (1 + 1e-6)) == m + 1
    assert 0.8 * 987 < estimated_cup_modes(wm, 36e-3, 37.5e-3, t, True, 50e3) < MAX_MODAL_MODES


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
    many, past the limit, though the mesh resolves it (a 0.5 mm wall's t/2 mesh resolves 245 kHz)."""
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


def test_a_mode_limit_above_the_coarse_mesh_refines_it_and_keys_the_cache(tmp_path, monkeypatch):
    """The small cup's 3 mm wall is resolved on t/2 to 40.9 kHz: modes to 45 kHz are solved on t/3
    (every one below the limit), cached under their own key beside the 12 kHz solve on t/2, and
    read back from the cache the second time."""
    from coupling.stages.sound_modal import case_cup_modes

    monkeypatch.setenv("GRAINDAMP_CACHE", str(tmp_path))
    container = (24.0e-3, 12.0e-3, 3.0e-3)
    case = lambda f: impact_case(lid=True, container=container, acoustic=MODAL + (("modal_f_max", f),))
    assert modal_resolved_frequency(case(12e3).wall_material, 3e-3, 2) < 45e3
    low = case_cup_modes(case(12e3))
    high = case_cup_modes(case(45e3))
    assert low.mesh_size == 3e-3 / 2 and high.mesh_size == 3e-3 / 3 and not high.from_cache
    assert high.frequency.max() < 45e3 and high.frequency.size > low.frequency.size
    assert len(list((tmp_path / "cup_modes").glob("*.npz"))) == 2
    again = case_cup_modes(case(45e3))
    assert again.from_cache and np.array_equal(again.frequency, high.frequency)


def test_the_default_wall_model_is_modal_where_the_cup_fits_it_else_plate_and_check_says_why():
    """The paper's cup (about 213 modes below 20 kHz by the estimate) takes the modal default; a
    0.5 mm wall of the same cup (the estimate: over 1000 modes) falls back to plate, and check
    prints the reason with the key and the estimated count; a wall model the case sets is kept."""
    paper = impact_case(lid=True, container=(72e-3, 37.5e-3, 5e-3), acoustic=())
    assert paper.acoustic.wall_model == "modal"
    thin = impact_case(lid=True, container=(72e-3, 37.5e-3, 0.5e-3), acoustic=())
    n = estimated_cup_modes(thin.wall_material, 36e-3, 37.5e-3, 0.5e-3, True, 20e3)
    assert n > MAX_MODAL_MODES and thin.acoustic.wall_model == "plate"
    kept = impact_case(lid=True, container=(72e-3, 37.5e-3, 5e-3), acoustic=(("wall_model", "infinite_plate"),))
    assert kept.acoustic.wall_model == "infinite_plate"

    proc = graindamp("check", QUICKSTART)
    assert proc.returncode == 0, proc.stderr
    assert "wall model modal (clamped, modes to 20000 Hz" in proc.stdout and "[the default]" in proc.stdout
    proc = graindamp("check", QUICKSTART, "--set", "container.wall_thickness=0.0005")
    assert proc.returncode == 0, proc.stderr
    assert (f"wall model plate [the default falls back to plate: the modal model cannot take this cup "
            f"(acoustic.wall_model = modal allows at most {MAX_MODAL_MODES} modes below 20000 Hz "
            f"(acoustic.modal_f_max), this cup has about {n:.0f})]") in proc.stdout
    proc = graindamp("check", QUICKSTART, "--set", 'acoustic.wall_model="plate"')
    assert "wall model plate [set in the case]" in proc.stdout


def test_a_given_mode_limit_asks_for_the_modal_default_and_is_checked():
    """With the wall model left to its default, a modal_f_max beyond the finest mesh is still an
    error naming the key (not a silent fall back to plate); without the sound stage the unused
    wall model resolves to plate."""
    with pytest.raises(CaseError, match=r"acoustic\.modal_f_max"):
        impact_case(lid=True, container=(72e-3, 37.5e-3, 5e-3), acoustic=(("modal_f_max", 100e3),))
    from coupling.case import load_case
    assert load_case(QUICKSTART, ['case.physics=["dem"]']).acoustic.wall_model == "plate"
