"""The LIGGGHTS side of bench/dem_throughput.py (bench/_liggghts.py) writes the scene graindamp runs.

What can go wrong in translating a Model: the container mesh (not closed, normals inward, off
the radius), the data file (positions or radii rounded), the material numbers (a mixing rule or
the damping mapping wrong). The last test, only where ``liggghts`` is installed, runs the deck
and checks the rebound of a ball on the floor and of two balls on each other against the
requested restitutions and against graindamp on the same scene.
"""

from __future__ import annotations

from collections import Counter
import math
from pathlib import Path
import re
import sys

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from bench import _liggghts as L  # noqa: E402
from dem.model import Container, Drive, Elastic, Friction, build_model  # noqa: E402

STEEL = Elastic(7800.0, 2.06e11, 0.3)
PMMA = Elastic(1190.0, 1.204e9, 0.37)
PP = Friction(0.8, 0.3, 0.01)   # particle–particle and particle–wall differ, so a swap shows
PW = Friction(0.92, 0.25, 0.02)
CUP = Container(0.036, 0.0375, True)


def scene(radius, container=CUP, drive=Drive(100.0, 1.49e-4), gravity=9.79, scale=1.0):
    return build_model(radius, STEEL, PMMA, PP, PW, container, drive, 1e-6, gravity=gravity,
                       stiffness_scale=scale)


@pytest.mark.parametrize("segments", [12, L.SEGMENTS])
def test_cup_mesh_is_closed_outward_and_on_the_container(segments, tmp_path):
    tris = L.cup_triangles(CUP, segments)
    # closed and consistently oriented: every directed edge once, and its reverse once
    directed = Counter((tuple(t[k]), tuple(t[(k + 1) % 3])) for t in tris for k in range(3))
    assert all(c == 1 for c in directed.values())
    assert all(directed[(b, a)] == 1 for a, b in directed)
    undirected = Counter(frozenset(e) for e in directed)
    assert set(undirected.values()) == {2}
    v = tris.reshape(-1, 3)
    rho = np.hypot(v[:, 0], v[:, 1])
    rv = rho.max()
    # outward: the enclosed (signed) volume is the prism on the vertex polygon, positive
    vol = np.einsum("ij,ij->i", tris[:, 0], np.cross(tris[:, 1], tris[:, 2])).sum() / 6.0
    prism = 0.5 * segments * rv**2 * math.sin(2 * math.pi / segments) * CUP.inner_height
    assert vol == pytest.approx(prism, rel=1e-12)
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    centre = np.array([0.0, 0.0, 0.5 * CUP.inner_height])
    assert np.all(np.einsum("ij,ij->i", n, tris.mean(axis=1) - centre) > 0.0)
    # the cylinder's vertices on one ring (the caps' other vertices inside it), and the wall
    # straddles the inner radius: a facet's middle as far inside it as its vertices are outside
    # (within the sag R (1 - cos(π/n)))
    side = np.abs(rho - rv) < 1e-12 * rv
    assert len(np.unique(v[side], axis=0)) == 2 * segments and np.all(rho[~side] < rv)
    sag = CUP.inner_radius * (1.0 - math.cos(math.pi / segments))
    mid = rv * math.cos(math.pi / segments)
    assert rv - CUP.inner_radius == pytest.approx(CUP.inner_radius - mid, rel=1e-9)
    assert 0.0 < rv - CUP.inner_radius < sag
    assert np.all((v[:, 2] == 0.0) | (v[:, 2] == CUP.inner_height))
    # the STL file holds the same triangles
    L.write_stl(tmp_path / "cup.stl", tris)
    assert np.array_equal(L.read_stl(tmp_path / "cup.stl"), tris)


def test_open_cup_has_no_lid():
    tris = L.cup_triangles(Container(0.01, 0.02, False), 8)
    top = np.all(tris[:, :, 2] == 0.02, axis=1)
    assert not top.any() and len(tris) == len(L.cup_triangles(Container(0.01, 0.02, True), 8)) - len(L._cap(
        np.zeros((8, 2)), 1.0))


def test_cap_is_the_disc():
    """The caps tile the rim polygon (areas add up, every triangle counter-clockwise) with far fewer
    triangles meeting at the axis than the rim has points."""
    n, r = L.SEGMENTS, 0.036
    th = 2 * np.pi * np.arange(n) / n
    cap = L._cap(np.stack([r * np.cos(th), r * np.sin(th)], axis=1), r)
    u, w = cap[:, 1] - cap[:, 0], cap[:, 2] - cap[:, 0]
    a = 0.5 * (u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0])
    assert np.all(a > 0.0)
    assert a.sum() == pytest.approx(0.5 * n * r**2 * math.sin(2 * math.pi / n), rel=1e-12)
    at_axis = np.any(np.all(cap == 0.0, axis=2), axis=1).sum()
    assert at_axis == 45
    assert L.segments_for(0.036) == L.SEGMENTS and L.segments_for(0.01) % 32 == 16


def test_data_file_round_trips_positions_and_radii_exactly(tmp_path):
    rng = np.random.default_rng(3)
    r = rng.uniform(0.7e-3, 1.3e-3, 9)
    x = rng.uniform(-0.02, 0.02, (9, 3)) + [0.0, 0.0, 0.02]
    m = scene(r)
    L.write_data(tmp_path / "bed.data", x, m)
    x2, r2, rho = L.read_data(tmp_path / "bed.data")
    assert np.array_equal(x2, x) and np.array_equal(r2, r)
    assert np.all(rho == STEEL.density)
    # the box holds the container over its stroke and every particle
    text = (tmp_path / "bed.data").read_text()
    zlo, zhi = map(float, re.search(r"(\S+) (\S+) zlo zhi", text).groups())
    assert zlo < -m.drive.amplitude and zhi > CUP.inner_height + m.drive.amplitude
    assert "9 atoms" in text


@pytest.mark.parametrize("scale", [1.0, 0.01])
def test_deck_material_numbers_are_the_models(scale):
    m = scene(np.full(4, 1e-3), scale=scale)
    d = L.deck(m, "bed.data", "cup.stl", [100, 200], 10)
    got = L.parse_numbers(d)
    E, nu = got["youngsModulus"], got["poissonsRatio"]
    e, mu, mur = got["coefficientRestitution"], got["coefficientFriction"], got["coefficientRollingFriction"]
    for (i, j), law in (((0, 0), m.pp), ((0, 1), m.pw)):
        # LIGGGHTS's mixing rules and its EDEM damping ratio, from the numbers in the deck
        yeff = 1.0 / ((1 - nu[i] ** 2) / E[i] + (1 - nu[j] ** 2) / E[j])
        geff = 1.0 / (2 * (2 - nu[i]) * (1 + nu[i]) / E[i] + 2 * (2 - nu[j]) * (1 + nu[j]) / E[j])
        le = math.log(e[i][j])
        assert yeff == pytest.approx(law.e_eff, rel=1e-13)
        assert geff == pytest.approx(law.g_eff, rel=1e-13)
        assert le / math.sqrt(le * le + math.pi**2) == pytest.approx(law.beta, rel=1e-13)
        assert mu[i][j] == law.mu_s and mur[i][j] == law.mu_r
        assert e[i][j] == e[j][i] and mu[i][j] == mu[j][i]
    assert f"timestep {m.time_step!r}" in d and f"neighbor {m.skin!r} bin" in d
    assert f"gravity {m.gravity!r} vector 0. 0. -1." in d
    assert f"wiggle amplitude 0. 0. {m.drive.amplitude!r} period {1.0 / m.drive.frequency!r}" in d
    assert d.count("limitForce on") == 2 and d.count("rolling_friction cdt") == 2
    assert [int(n) for n in re.findall(r"^run (\d+)$", d, re.M)] == [100, 200]


def test_log_parser_reads_each_run():
    log = """Memory usage per processor = 9.1 Mbytes
    Step    Atoms         KinEng            rke          ncont
       0        2  4.0840704e-06              0              0
     100        2  4.1000793e-06          1e-12              2
Loop time of 0.5 on 1 procs for 100 steps with 2 atoms, finish time Thu Dec 17 16:33:21 2026
    Step    Atoms         KinEng            rke          ncont
     100        2  4.1000793e-06          1e-12              2
     300        2  3.0e-06                2e-12              0
Loop time of 1.25 on 1 procs for 200 steps with 2 atoms, finish time Thu Dec 17 16:33:22 2026
"""
    runs = L.parse_log(log)
    assert [(r["loop"], r["steps"], r["atoms"]) for r in runs] == [(0.5, 100, 2), (1.25, 200, 2)]
    assert list(runs[1]["thermo"]["step"]) == [100.0, 300.0]
    assert list(runs[1]["thermo"]["kineng"]) == [4.1000793e-06, 3.0e-06]


def _dump_velocities(path) -> np.ndarray:
    lines = Path(path).read_text().splitlines()
    last = max(k for k, ln in enumerate(lines) if ln.startswith("ITEM: ATOMS"))
    rows = np.array([list(map(float, ln.split())) for ln in lines[last + 1:] if ln.strip()])
    return rows[np.argsort(rows[:, 0])][:, 1:4]


@pytest.mark.skipif(L.executable() is None, reason="liggghts is not installed")
def test_rebounds_match_restitution_and_graindamp(tmp_path):
    """One ball falls on the floor (particle–wall e), two meet head-on mid-air (particle–particle
    e); no gravity, so each rebound speed over the impact speed is the restitution. Softened 100x,
    so that dt = 1e-6 resolves a steel–steel contact (some 40 steps; unsoftened, 7 steps put
    the realised e 3 % off in both codes)."""
    from dem.simulation import Simulation

    r = 1e-3
    m = scene(np.full(3, r), container=Container(0.01, 0.02, True), drive=Drive(0.0, 0.0), gravity=0.0,
              scale=0.01)
    gap = 1e-4
    x = np.array([[0.002, 0.001, r + gap],                 # off the fan's centre vertex
                  [-0.003 - r - gap, -0.004, 0.01], [-0.003 + r + gap, -0.004, 0.01]])
    v = np.array([[0.0, 0.0, -0.5], [0.25, 0.0, 0.0], [-0.25, 0.0, 0.0]])
    steps = 1000
    extra = "\n".join([*(f"group b{k + 1} id {k + 1}\nvelocity b{k + 1} set {float(a)!r} {float(b)!r} {float(c)!r}"
                         for k, (a, b, c) in enumerate(v)),
                       f"dump d all custom {steps} vel.dump id vx vy vz"])
    L.run(m, x, tmp_path, [steps], steps, extra=extra, timeout=60)
    vl = _dump_velocities(tmp_path / "vel.dump")
    sim = Simulation(m, x, v)
    sim.run(steps - 1)
    sim.step(record=True)
    vg = sim.sample().v
    for vel in (vl, vg):
        assert vel[0, 2] / 0.5 == pytest.approx(PW.restitution, rel=0.02)
        assert -vel[1, 0] / 0.25 == pytest.approx(PP.restitution, rel=0.02)
        assert vel[1, 0] == pytest.approx(-vel[2, 0], rel=1e-9)
    # the same contact law: the rebounds agree far closer than the 2 % either has to e (measured
    # 2.7e-5 m/s apart; LIGGGHTS's dump prints six digits)
    assert np.abs(vl - vg).max() < 1e-4
