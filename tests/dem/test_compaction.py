"""Bed compaction by annealed taps (dem.packing: Compaction, compact, settled_bed).

A loose settled bed tapped 20 times (Γ 3 → 0.4 at 50 Hz) and settled again is denser and at
rest, is cached under a key of its own that every tap parameter changes, and then stays put
when driven below lift-off, where the uncompacted bed sinks. A bed without compaction is the
bed (and the key) it was before compaction existed.
"""

import numpy as np
import pytest

from dem.model import Container, Drive, Elastic, Friction, build_model, rayleigh_time
from dem.packing import Compaction, bed_key, bed_metrics, settled_bed

R = 1.0e-3
STEEL = Elastic(7800.0, 2.06e11, 0.3)
PMMA = Elastic(1190.0, 1.204e9, 0.37)
TOL, BUDGET = 1e-4, 0.3   # settle tolerance (KE per ball / m g d) and time: the loose bed is a fast one
TAPS = Compaction(20, 3.0)


def loose_model(restitution=0.92, lid=True):
    """120 steel balls of 2 mm in an 8 mm cup, fast-preset contacts, driven at 50 Hz, Γ 0.8."""
    fr = Friction(restitution, 0.3, 0.01)
    return build_model(np.full(120, R), STEEL, PMMA, fr, fr, Container(4e-3, 0.03, lid),
                       Drive(50.0, 0.8 * 9.79 / (2 * np.pi * 50) ** 2), 0.5 * rayleigh_time(R, STEEL, 0.01),
                       stiffness_scale=0.01)


@pytest.fixture(scope="module")
def beds(tmp_path_factory):
    cache = tmp_path_factory.mktemp("beds")
    m = loose_model()
    x0, r0 = settled_bed(m, 1, cache_dir=cache, tolerance=TOL, max_time=BUDGET)
    x1, r1 = settled_bed(m, 1, cache_dir=cache, tolerance=TOL, max_time=BUDGET, compaction=TAPS)
    return m, cache, x0, r0, x1, r1


def test_taps_compact_a_loose_bed_and_leave_it_at_rest(beds):
    """Measured: the centre of mass falls 0.85 mm (10.82 → 9.97 mm) and the packing fraction
    from it rises 0.462 → 0.502; asserted: at least 0.5 mm and 0.025."""
    m, _, x0, _, x1, r1 = beds
    c = r1["compaction"]
    assert c["before"] == pytest.approx(bed_metrics(m, x0))  # it started from the settled bed
    assert c["after"] == pytest.approx(bed_metrics(m, x1))
    assert c["com_drop"] > 0.5e-3
    assert c["after"]["packing_fraction"] - c["before"]["packing_fraction"] > 0.025
    assert (c["taps"], c["gamma_first"], c["gamma_last"]) == (20, 3.0, pytest.approx(0.4))
    assert r1["quiescent"] and r1["stiff"]["ke_ratio"] < TOL
    # every ball is in the cup: none pressed into a wall by more than 10 % of its radius (the
    # fast preset's PMMA walls are soft: the deepest measured was 5.3 % at the bottom, 4.5 % at the side)
    rho = np.hypot(x1[:, 0], x1[:, 1])
    assert rho.max() <= 4e-3 - 0.9 * R and x1[:, 2].min() >= 0.9 * R


def test_the_compacted_bed_is_cached_and_reused(beds):
    m, cache, _, _, x1, r1 = beds
    assert r1["cached"] is None
    key = bed_key(m, 1, tolerance=TOL, max_time=BUDGET, compaction=TAPS)
    assert (cache / f"{key}.npz").exists()
    x2, r2 = settled_bed(m, 1, cache_dir=cache, tolerance=TOL, max_time=BUDGET, compaction=TAPS)
    assert r2["cached"] == str(cache / f"{key}.npz")
    np.testing.assert_array_equal(x2, x1)
    assert r2["compaction"] == r1["compaction"]


def test_the_compacted_bed_stays_put_below_lift_off(beds):
    """Driven 6 periods at Γ 0.8 with the run's contacts, the uncompacted bed's centre of mass
    sank 81 µm in the measurement and the compacted one's moved +0.5 µm (it rose 20 µm in the
    first period and came back); asserted: more than 40 µm down against less than 20 µm."""
    from dataclasses import replace

    from dem.simulation import Simulation

    m, _, x0, _, x1, _ = beds
    per = int(round(0.02 / m.time_step))
    run = replace(m, time_step=0.02 / per)
    change = {}
    for name, x in (("loose", x0), ("compacted", x1)):
        sim = Simulation(run, x)
        sim.run(6 * per - 1)
        sim.step(record=True)
        change[name] = bed_metrics(m, sim.sample().x)["com_height"] - bed_metrics(m, x)["com_height"]
    assert change["loose"] < -40e-6
    assert abs(change["compacted"]) < 20e-6


def test_every_compaction_parameter_is_in_the_key():
    m = loose_model()
    key = lambda c, model=m: bed_key(model, 1, tolerance=TOL, max_time=BUDGET, compaction=c)
    keys = {key(TAPS), key(Compaction(21, 3.0)), key(Compaction(20, 2.5)),
            key(Compaction(20, 3.0, final_gamma=0.5)), key(Compaction(20, 3.0, frequency=60.0)),
            key(TAPS, loose_model(restitution=0.5)), key(TAPS, loose_model(lid=False)), key(None)}
    assert len(keys) == 8
    assert key(Compaction(0)) == key(None)  # no taps: no compaction


def test_a_bed_without_compaction_is_the_bed_of_before():
    """The key and the settled positions of the cache test's 40-ball bed, as dem.packing gave
    them before compaction existed (same machine and Warp build: the settle is deterministic)."""
    fr = Friction(0.92, 0.3, 0.01)
    m = build_model(np.full(40, R), STEEL, PMMA, fr, fr, Container(4e-3, 0.02, False), Drive(0.0, 0.0),
                    0.2 * rayleigh_time(R, STEEL, 0.01), stiffness_scale=0.01)
    assert bed_key(m, 1, tolerance=1e-5, max_time=0.5) == "663ed9cc6afef5a2b77e"
    assert bed_key(m, 1, tolerance=1e-5, max_time=0.5, compaction=None) == "663ed9cc6afef5a2b77e"
    x, report = settled_bed(m, 1, cache_dir=None, max_time=2e-3)
    assert "compaction" not in report
    assert float(x[:, 2].sum()) == pytest.approx(0.2216094721952509, abs=1e-9)
    np.testing.assert_allclose(x[7], [-0.002137567299361117, -0.0012251672927274758, 0.0027417403893667132],
                               atol=1e-10)
