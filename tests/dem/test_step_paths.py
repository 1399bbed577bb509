"""Bit-identity of the DEM's step paths.

``Simulation.run`` advances plain steps several at a time in one launch of the fused kernel
(``kernels.step_kernels(...).advance``) where no Python is needed between them, and single
steps through the same kernel; with several threads and large enough pair lists it launches
the pair and particle kernels per step over ranges on the threads. All of these must give
the same bits as each other and as the code before the fused kernel existed:

- the reference digests in ``data/step_reference.json`` were written by this file
  (``python tests/dem/test_step_paths.py --write``) at commit 0a3384b, before any of the
  changes that cut the per-step overhead. Warp compiles CPU kernels with ``-march=native``,
  so the bits depend on the CPU's instruction set: the file records the CPU target it was
  made on, and the comparison is skipped (saying so) on another one;
- the per-step kernels, the fused kernel and 1, 2 and 4 threads are compared in-process on
  any machine.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
import sys

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from dem.ledger import AIR_DRAG  # noqa: E402
from dem.model import Container, Drive, Elastic, Friction, build_model, rayleigh_time  # noqa: E402
from dem.simulation import Simulation  # noqa: E402

REFERENCE = Path(__file__).with_name("data") / "step_reference.json"
STEEL = Elastic(7800.0, 2.06e11, 0.3)
PMMA = Elastic(1190.0, 1.204e9, 0.37)
R = 1.0e-3
G = 9.79

# two small scenes that between them touch every branch of the step: pair and wall contacts
# (bottom, side, lid), sliding and rolling, list rebuilds, heat booking on and off, an open top
SCENES = {
    "cup_heat_lid": dict(n=24, container=Container(5.0e-3, 9.0e-3, True), gamma=8.0, heat=True,
                         e=0.7, mu_s=0.3, mu_r=0.02),
    "open_top": dict(n=12, container=Container(4.0e-3, 20.0e-3, False), gamma=3.0, heat=False,
                     e=0.92, mu_s=0.5, mu_r=0.01),
}


def positions(n: int, c: Container, seed: int) -> np.ndarray:
    """n non-overlapping balls on a jittered cubic grid inside the container, bottom first."""
    s = 2.2 * R
    axis = np.arange(-c.inner_radius + 1.1 * R, c.inner_radius - R, s)
    zs = np.arange(1.1 * R, c.inner_height - R, s)
    X, Y, Z = np.meshgrid(axis, axis, zs, indexing="ij")
    x = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    x = x[np.hypot(x[:, 0], x[:, 1]) < c.inner_radius - 1.1 * R]
    x = x[np.argsort(x[:, 2], kind="stable")][:n]
    assert len(x) == n, "container too small for the scene"
    return x + np.random.default_rng(seed).uniform(-0.05 * R, 0.05 * R, x.shape)


def scene(name: str, threads: int = 1) -> Simulation:
    p = SCENES[name]
    fr = Friction(p["e"], p["mu_s"], p["mu_r"])
    omega = 2.0 * math.pi * 100.0
    model = build_model(np.full(p["n"], R), STEEL, PMMA, fr, fr, p["container"],
                        Drive(100.0, p["gamma"] * G / omega**2), 0.2 * rayleigh_time(R, STEEL, 0.01),
                        gravity=G, stiffness_scale=0.01, restitution_mapping="edem",
                        threads=threads, heat=p["heat"])
    x = positions(p["n"], p["container"], 1)
    rng = np.random.default_rng(2)
    return Simulation(model, x, rng.normal(0.0, 0.3, x.shape), rng.normal(0.0, 100.0, x.shape))


def _digest(*arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def sample_digest(s) -> str:
    extra = [s.heat_particle, s.heat_wall] if s.heat_particle is not None else []
    # the reference predates the ledger's AIR_DRAG column, zero in these scenes (no air)
    assert not s.ledger_particle[:, AIR_DRAG:].any()
    return _digest(s.x, s.v, s.w, s.ledger_particle[:, :AIR_DRAG], s.wall_force_on_particles,
                   np.array([s.time, s.elastic, s.pp_contacts, s.pw_contacts]), *extra)


def forces_digest(f) -> str:
    order = np.argsort(f.ids)  # in original particle order, as the samples are
    return _digest(f.x[order], f.force[order], f.wall_force[order], np.array([f.time]))


def trajectory(sim: Simulation) -> dict:
    """Digests of every sample and force record of a fixed schedule of run and step calls,
    chosen so that chunks of plain steps end on records, on force records, on rebuilds and at
    the end of a run call."""
    samples, forces = [], []
    on_sample = lambda s: samples.append(sample_digest(s))
    on_forces = lambda f: forces.append(forces_digest(f))
    sim.run(157)
    sim.step(record=True)
    on_sample(sim.sample())
    sim.run(800, record_every=37, on_sample=on_sample, force_every=13, on_forces=on_forces)
    sim.step(on_forces=on_forces)
    sim.run(300, record_every=1, on_sample=on_sample)
    sim.run(1001, record_every=250, on_sample=on_sample)
    sim.step(record=True, on_forces=on_forces)
    last = sim.sample()
    on_sample(last)
    return {"samples": samples, "forces": forces, "rebuilds": sim.rebuilds, "steps": sim.step_count,
            "final_x": last.x.tolist()}


def cpu_target() -> str:
    """The Warp version and CPU target hash its kernels were compiled for (the bits depend on both)."""
    import warp as wp
    from warp._src import context

    from dem import warp_init
    warp_init.init("cpu")
    try:
        target = context._get_cpu_target_hash("-march=native")
    except Exception:  # a Warp without it: compare anyway
        target = "unknown"
    return f"warp {wp.config.version} cpu {target}"


def write_reference():
    out = {"target": cpu_target(), "scenes": {name: trajectory(scene(name)) for name in SCENES}}
    REFERENCE.parent.mkdir(parents=True, exist_ok=True)
    REFERENCE.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {REFERENCE}")


@pytest.fixture(scope="module")
def reference() -> dict:
    return json.loads(REFERENCE.read_text())


@pytest.fixture(scope="module")
def fused_runs() -> dict:
    return {name: trajectory(scene(name)) for name in SCENES}


@pytest.mark.parametrize("name", SCENES)
def test_matches_the_code_before_the_fused_kernel(name, reference, fused_runs):
    """Every sample and force record of the default path (the fused kernel) is the one the
    per-step code of 0a3384b gave, bit for bit."""
    if reference["target"] != cpu_target():
        pytest.skip(f"reference made for {reference['target']}, this machine is {cpu_target()}: "
                    "-march=native bits differ between CPUs (the in-process comparisons still run)")
    got, ref = fused_runs[name], reference["scenes"][name]
    assert got["steps"] == ref["steps"] and got["rebuilds"] == ref["rebuilds"]
    assert len(ref["samples"]) > 300 and len(ref["forces"]) > 50
    bad = [k for k, (a, b) in enumerate(zip(got["samples"], ref["samples"])) if a != b]
    assert not bad, f"samples differ from record {bad[0]} on"
    assert got["forces"] == ref["forces"]
    assert got["final_x"] == ref["final_x"]


def test_scenes_cover_the_step():
    """The reference is only worth its bits if the scenes touch what a step does: contacts
    between particles and with all three walls (the open top has no lid), rebuilds, heat."""
    seen = {}
    for name in SCENES:
        sim = scene(name)
        walls = np.zeros(3, int)
        pp = [0]

        def on(s):
            walls[:] += (np.abs(s.wall_force_on_particles).sum(axis=2) > 0).sum(axis=0)
            pp[0] = max(pp[0], s.pp_contacts)
        sim.run(2000, record_every=10, on_sample=on)
        seen[name] = (walls.copy(), pp[0], sim.rebuilds, sim.sample())
    walls, pp, rebuilds, last = seen["cup_heat_lid"]
    assert (walls > 0).all() and pp >= 2 and rebuilds > 10
    assert last.heat_particle.sum() > 0 and last.ledger[:8].min() > 0
    walls, pp, rebuilds, _ = seen["open_top"]
    assert walls[0] > 0 and walls[1] > 0 and walls[2] == 0 and pp >= 1 and rebuilds > 10


@pytest.mark.parametrize("name", SCENES)
def test_per_step_kernels_give_the_fused_kernels_bits(name, fused_runs):
    sim = scene(name)
    sim.fuse_steps = False
    sim.run(5)
    assert not sim._fused
    sim = scene(name)
    sim.fuse_steps = False
    assert trajectory(sim) == fused_runs[name]


def test_threads_give_identical_bits(monkeypatch, fused_runs):
    """With the split threshold lowered to 8, the 24-ball scene's pair and particle kernels are
    split over 2 and 4 threads (per-step launches); each pair writes its own slot and each
    particle its own rows, so every bit matches one thread's fused kernel."""
    monkeypatch.setattr(Simulation, "SPLIT_MIN", 8)
    for threads in (2, 4):
        sim = scene("cup_heat_lid", threads=threads)
        sim.run(1)
        pair_cmds, particle_cmds = sim._commands()
        assert not sim._fused and len(pair_cmds) == threads and len(particle_cmds) == threads
        sim = scene("cup_heat_lid", threads=threads)
        assert trajectory(sim) == fused_runs["cup_heat_lid"], f"{threads} threads"


def test_open_pairs_hold_zero_records():
    """The gathers add every listed pair's record without looking at its contact flag, which is
    exact only because an open pair's record is all zeros (adding a zero leaves a sum that
    started at +0 unchanged). Checked on both scenes at many stopping points, between and
    right after list rebuilds, and in contact records' favour: some pairs open, some closed."""
    opened = closed = 0
    for name in SCENES:
        sim = scene(name)
        for k in range(60):
            sim.run(17 + k % 5)  # stops at different phases of the rebuild cycle
            on = sim.p_on.numpy()[: sim.npairs]
            rec = sim.p_f.numpy()[: sim.npairs]
            if sim._rebuild_requested() or sim.step_count == 0:
                continue
            assert not rec[on == 0].any(), f"{name}: an open pair's record is not zero"
            opened += int((on == 0).sum())
            closed += int((rec[on != 0] != 0).any(axis=1).sum())
    assert opened > 100 and closed > 10, (opened, closed)


def test_plain_steps_take_one_launch_per_rebuild(monkeypatch):
    """run(n) launches the fused kernel once per stretch between rebuilds (and once per
    drive-table refill), not once per step; each record and each force record ends a stretch."""
    from dem import simulation as S

    sim = scene("cup_heat_lid")
    launches = [0]
    real = S._Replay.launch

    def counted(self):
        launches[0] += 1
        real(self)
    monkeypatch.setattr(S._Replay, "launch", counted)
    r0 = sim.rebuilds
    sim.run(3000)
    plain = launches[0]
    rebuilds = sim.rebuilds - r0
    assert rebuilds > 10
    assert plain <= rebuilds + 3000 // S.DRIVE_ROWS + 2, (plain, rebuilds)
    launches[0], r0, s0 = 0, sim.rebuilds, sim.step_count
    sim.run(1000, record_every=50, force_every=20, on_forces=lambda f: None)
    ends = sum(1 for s in range(s0, s0 + 1000) if s % 50 == 0 or s % 20 == 0)
    assert launches[0] <= ends + (sim.rebuilds - r0) + 2, (launches[0], ends)


if __name__ == "__main__" and "--write" in sys.argv:
    write_reference()
