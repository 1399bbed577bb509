"""fidelity = "auto" (coupling.case.auto_fidelity): the bed's Hertz resonance against analytic
answers, and the choice for three scenes against the model's stated rule, re-derived here with
numpy's dense eigensolver and the Hertz formulas rather than with the module's functions."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from coupling.case import CaseError, load_case, resolve_case
from coupling.case import auto_fidelity as af
from coupling.cli import format_case

REPO = Path(__file__).resolve().parents[2]
CASES = REPO / "cases"
STEEL = (7800.0, 2.06e11, 0.3)   # ρ, E, ν: the cases' steel_304
PMMA = (1190.0, 1.204e9, 0.37)
G = 9.79
SCALES, FRACTIONS = (0.01, 0.03, 0.1, 0.3, 1.0), (0.5, 0.35, 0.2)   # the documented ladder


def e_star(a, b):
    return 1.0 / ((1 - a[2] ** 2) / a[1] + (1 - b[2] ** 2) / b[1])


def f_bed(count, d, inner_radius, s, g=G):
    """Lowest axial frequency of the chain of docs/fidelity_auto.md, by a dense eigensolve."""
    per_layer = math.floor(math.pi * inner_radius**2 / (math.sqrt(3) / 2 * d * d))
    n = math.ceil(count / per_layer)
    m = STEEL[0] * math.pi / 6 * d**3
    k = lambda load, e, r: 1.5 * (4 / 3 * e * math.sqrt(r)) ** (2 / 3) * load ** (1 / 3)
    springs = [k((i + 1) * m * g, s * e_star(STEEL, STEEL), d / 4) for i in range(n - 1)]
    springs.append(k(n * m * g, s * e_star(STEEL, PMMA), d / 2))
    K = np.zeros((n, n))
    for i, ki in enumerate(springs):  # spring i joins ball i to ball i+1 (the last: to the floor)
        K[i, i] += ki
        if i + 1 < n:
            K[i + 1, i + 1] += ki
            K[i, i + 1] = K[i + 1, i] = -ki
    return math.sqrt(np.linalg.eigvalsh(K / m).min()) / (2 * math.pi)


def rest_error(steps, e):
    """The stated restitution rule: the worst error measured at or above the next coarser measured
    step count, in the row of the next lower measured e; 5e-4 at the table's resolution."""
    points = json.loads((REPO / "coupling/case/data/restitution_steps.json").read_text())["points"]
    rows = sorted(float(x) for x in points)
    row = max([r for r in rows if r <= e], default=rows[0])
    pts = [(float(n), float(x)) for n, x in points[repr(row)]]
    coarser = [n for n, _ in pts if n <= steps]
    if not coarser:
        return math.inf
    return max(max(x for n, x in pts if n >= max(coarser)), 5e-4)


def expected_choice(count, d, inner_radius, f, gamma, e=0.92, target=0.02):
    """(stiffness_scale, fraction) by the model's stated rule, with its calibration re-derived."""
    ratio_req = f_bed(2000, 2e-3, 36e-3, 0.01) / 100.0          # the e point of docs/fidelity.md
    a_res = 0.019 / (ratio_req**-2 - (100.0 / f_bed(2000, 2e-3, 36e-3, 1.0)) ** 2)
    r, rho, E, nu = d / 2, *STEEL
    v = 2 * gamma * G / (2 * math.pi * f)                       # 2 A ω
    real = f_bed(count, d, inner_radius, 1.0) / f
    layers = math.ceil(count / math.floor(math.pi * inner_radius**2 / (math.sqrt(3) / 2 * d * d)))
    best = None
    for s in SCALES:
        ratio = f_bed(count, d, inner_radius, s) / f
        if s < 1 and (ratio < ratio_req or layers > 2):  # softening is calibrated on 2 layers only
            continue
        res = 0.0 if s == 1 else a_res * (ratio**-2 - real**-2)
        m_eff, e_eff = 0.5 * rho * 4 / 3 * math.pi * r**3, s * E / (2 * (1 - nu**2))
        t_c = 2.868 * (m_eff**2 / (0.5 * r * e_eff**2 * v)) ** 0.2
        t_r = math.pi * r * math.sqrt(rho / (s * E / (2 * (1 + nu)))) / (0.1631 * nu + 0.8766)
        for fr in FRACTIONS:
            if rest_error(t_c / (fr * t_r), e) + res <= target and (best is None or fr * t_r > best[2]):
                best = (s, fr, fr * t_r)
    return best[:2]


def auto(path, *sets):
    return load_case(path, ['case.fidelity="auto"', 'case.physics=["dem"]', *sets])


def test_bed_frequency_is_the_hertz_chain():
    steel = af.Elastic(*STEEL)
    one = af.Scene(2e-3, steel, af.Elastic(*PMMA), 1, 36e-3, 100.0, 1e-4, G, 0.92)
    m = STEEL[0] * math.pi / 6 * 8e-9
    # one ball on the floor: k = dF/dδ at F = m g for F = (4/3) E* √R δ^(3/2)
    delta = (m * G / (4 / 3 * e_star(STEEL, PMMA) * math.sqrt(1e-3))) ** (2 / 3)
    k = 2 * e_star(STEEL, PMMA) * math.sqrt(1e-3 * delta)
    assert af.bed_frequency(one, 1.0) == pytest.approx(math.sqrt(k / m) / (2 * math.pi), rel=1e-12)
    big = af.scene_of(load_case(CASES / "state_e_gas_like.toml"))
    assert af.bed_layers(big.count, big.diameter, big.inner_radius) == 15
    for s in (0.01, 0.3):  # every k scales as s^(2/3), so f_bed as s^(1/3)
        assert af.bed_frequency(big, s) == pytest.approx(s ** (1 / 3) * af.bed_frequency(big, 1.0), rel=1e-10)
        assert af.bed_frequency(big, s) == pytest.approx(f_bed(17048, 2e-3, 36e-3, s), rel=1e-10)


def test_calibration_points_are_where_the_doc_says():
    # R is the e point's ratio (1.9 % measured, within 2 %); the b point at x0.1 (17 %) lies below it
    assert af.RATIO == pytest.approx(f_bed(2000, 2e-3, 36e-3, 0.01) / 100.0, rel=1e-10)
    assert af.RATIO_LOWER == pytest.approx(f_bed(2000, 2e-3, 36e-3, 0.1) / 250.0, rel=1e-10)
    assert af.RATIO_LOWER < af.RATIO
    rows = {(c["state"], c["stiffness_scale"]): c for c in af.calibration() if c["bed"] == "calibration"}
    assert rows[("e", 0.01)]["predicted"] == pytest.approx(0.019, rel=1e-12)
    assert math.isinf(rows[("b", 0.1)]["predicted"]) and math.isinf(rows[("b", 0.01)]["predicted"])
    assert rows[("e", 0.1)]["predicted"] < 0.0058  # the check point: within that row's noise floor


@pytest.mark.parametrize("name, path, sets, bed, documented", [
    # state e's drive on the 2000-ball bed of docs/fidelity.md: softened like fast
    ("quickstart (state e's drive)", CASES / "quickstart.toml", [], (2000, 2e-3, 36e-3, 100.0, 6.0), (0.03, 0.5)),
    # state b on its own 557 g bed: its real-stiffness resonance is near R f already
    ("state b", CASES / "state_b_micro_vibration.toml", [], (17048, 2e-3, 36e-3, 250.0, 1.2), (1.0, 0.5)),
    # 60 balls of 5 mm at 50 Hz, Γ 3
    ("5 mm balls", CASES / "extreme_big_balls.toml", [], (60, 5e-3, 18e-3, 50.0, 3.0), (0.03, 0.5)),
])
def test_auto_picks_the_documented_setting(name, path, sets, bed, documented):
    case = auto(path, *sets)
    assert case.particles.count == bed[0]
    expected = expected_choice(*bed)
    assert expected == documented, name
    assert (case.dem.stiffness_scale, case.dem.time_step_fraction) == pytest.approx(expected, rel=1e-12)
    assert case.auto_fidelity["met"] and float(case.auto_fidelity["error"]) <= 0.02


def test_a_bed_deeper_than_the_calibration_bed_keeps_real_stiffness_at_any_target():
    # the paper's 15-layer bed at state e's drive: stiffness 0.3 clears R (8.03 f) yet was measured
    # about 10 % off, so no softened rung is offered there, however loose the target
    assert af.DEPTH_LIMIT == 2
    rows = {(c["bed"], c["stiffness_scale"]): c for c in af.calibration()}
    assert rows[("paper", 0.3)]["allowed_by_ratio"] and rows[("paper", 0.3)]["measured"] > 0.02
    assert rows[("paper", 0.3)]["ratio"] == pytest.approx(f_bed(17048, 2e-3, 36e-3, 0.3) / 100.0, rel=1e-10)
    for target in ("0.02", "0.5"):
        case = auto(CASES / "state_e_gas_like.toml", f"fidelity.target_error={target}")
        assert (case.dem.stiffness_scale, case.dem.time_step_fraction) == (1.0, 0.5)
        assert "15 layers are deeper than the 2" in case.auto_fidelity["softening_refused"]
    assert "softer contacts refused" in format_case(case)
    assert auto(CASES / "quickstart.toml").auto_fidelity["softening_refused"] == ""


def test_a_looser_target_softens_more_and_an_unreachable_one_says_so():
    loose = auto(CASES / "quickstart.toml", "fidelity.target_error=0.04")
    assert (loose.dem.stiffness_scale, loose.dem.time_step_fraction) == expected_choice(
        2000, 2e-3, 36e-3, 100.0, 6.0, target=0.04)
    assert loose.dem.time_step >= auto(CASES / "quickstart.toml").dem.time_step
    tight = auto(CASES / "quickstart.toml", "fidelity.target_error=1e-4")
    assert not tight.auto_fidelity["met"]
    assert "no rung meets it" in format_case(tight)


def test_sound_stage_rules_out_a_step_that_misses_the_courant_bound():
    # 5 mm steel at real stiffness, k-Wave at 1.5 mm: 0.5 t_R is 1.33e-6 s, above 0.3 dx / c
    case = load_case(CASES / "extreme_big_balls.toml", ['case.fidelity="auto"', "dem.stiffness_scale=1.0",
                                                         'acoustic.method="field"', "acoustic.grid_spacing=1.5e-3"])
    t_r = math.pi * 2.5e-3 * math.sqrt(STEEL[0] / (STEEL[1] / 2.6)) / (0.1631 * 0.3 + 0.8766)
    bound = 0.3 * 1.5e-3 / 343.2
    assert 0.5 * t_r > bound >= 0.35 * t_r
    assert (case.dem.stiffness_scale, case.dem.time_step_fraction) == (1.0, 0.35)
    assert case.acoustic.method == "field"


def test_explicit_keys_fix_their_knob():
    case = auto(CASES / "quickstart.toml", "dem.stiffness_scale=1.0")
    assert case.dem.stiffness_scale == 1.0 and case.auto_fidelity["stiffness_scale"] == 1.0
    case = auto(CASES / "quickstart.toml", "dem.time_step_fraction=0.2")
    assert case.dem.time_step_fraction == pytest.approx(0.2)


def test_manifest_and_check_record_the_choice():
    case = load_case(CASES / "quickstart.toml", ['case.fidelity="auto"', "fidelity.target_error=0.03"])
    d = json.loads(json.dumps(case.to_dict()))  # what manifest.json stores under "case"
    assert d["fidelity"] == "auto"
    rec = d["auto_fidelity"]
    assert rec["target_error"] == 0.03
    assert (rec["stiffness_scale"], rec["time_step_fraction"]) == (case.dem.stiffness_scale,
                                                                   case.dem.time_step_fraction)
    assert "auto_fidelity" not in case.identity()  # derived from the rest, like the warnings
    text = format_case(case)
    assert "fidelity auto" in text and f"stiffness_scale {case.dem.stiffness_scale:g}" in text
    assert "contact resonance" in text and "steps per contact" in text and "standard's steps" in text


@pytest.mark.parametrize("value", [0, 1, 1.5, -0.01, '"2 %"'])
def test_bad_target_error_names_the_key(value):
    with pytest.raises(CaseError, match=r"fidelity\.target_error"):
        load_case(CASES / "quickstart.toml", ['case.fidelity="auto"', f"fidelity.target_error={value}"])


def test_bad_target_error_exits_2():
    proc = subprocess.run([sys.executable, "-m", "coupling.cli", "check", str(CASES / "quickstart.toml"),
                           "--fidelity", "auto", "--set", "fidelity.target_error=0"],
                          cwd=REPO, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.startswith("error: fidelity.target_error = 0") and "(0, 1)" in proc.stderr


def test_data_file_is_table_a_of_docs_stability():
    sys.path.insert(0, str(REPO))
    from bench.fidelity_auto import table_a

    stored = json.loads((REPO / "coupling/case/data/restitution_steps.json").read_text())["points"]
    doc = table_a((REPO / "docs" / "stability.md").read_text())
    assert {repr(e): [list(p) for p in pts] for e, pts in doc.items()} == stored


def test_target_error_is_checked_and_flagged_where_unused():
    with pytest.raises(CaseError, match=r"fidelity\.target_error"):
        load_case(CASES / "quickstart.toml", ["fidelity.target_error=0"])
    case = load_case(CASES / "quickstart.toml", ["fidelity.target_error=0.05"])
    assert case.auto_fidelity is None and any("fidelity.target_error is used only" in w for w in case.warnings)
