"""Initial packings: place N spheres in the container and settle them under gravity.

Placement is a jittered hexagonal close-packed lattice at 1.06 diameters spacing, filled from
the bottom, so the bed starts near its final density and falls only a fraction of a diameter:
settling then takes tens of milliseconds instead of a pour. Settling runs in two phases:
contacts softened 100× (time step 0.2 Rayleigh times, so 10× larger) with low restitution until the bed is
quiescent, then a short relaxation at the run's own stiffness with periodic quenching
(velocities zeroed), because a bed settled soft carries overlaps ~20× too large for the
stiff contacts. Settling is preparation, not physics: its energy books are not kept. The criterion for "quiescent" is
the mean kinetic energy per particle relative to m g d.

Beds are cached as ``.npz`` files keyed by a hash of everything that shapes them (radii,
container, materials, contact laws, gravity, seed, and the settling tolerance and time budget),
so later cases skip settling. Only a bed that came to rest is stored: one that ran out of time
before it was quiescent is handed to the run that settled it (its report says so) and then
forgotten, so that a case with a longer budget or a stricter tolerance settles afresh.
"""

from dataclasses import replace
import hashlib
import json
import math
import os
from pathlib import Path
import tempfile

import numpy as np

from .model import Container, Drive, Model, PairLaw, rayleigh_time
from .restitution import damping_ratio


def lattice_positions(count: int, radius: float, container: Container, seed: int,
                      spacing: float = 1.06, jitter: float = 0.02) -> np.ndarray:
    """Jittered HCP sites inside the cylinder, bottom first (may rise above the lid)."""
    rng = np.random.default_rng(seed)
    d = 2.0 * radius
    s = spacing * d
    rmax = container.inner_radius - radius - 0.5 * (s - d)
    dz = s * math.sqrt(2.0 / 3.0)
    nxy = int(math.ceil(rmax / s)) + 2
    ii, jj = np.meshgrid(np.arange(-nxy, nxy + 1), np.arange(-nxy, nxy + 1), indexing="ij")
    base = np.stack([(ii + 0.5 * jj) * s, jj * s * math.sqrt(3.0) / 2.0], axis=-1).reshape(-1, 2)
    shifts = [np.array([0.0, 0.0]), np.array([0.5 * s, s / (2 * math.sqrt(3.0))]),
              np.array([s, s / math.sqrt(3.0)])]
    out = []
    layer = 0
    have = 0
    while have < count:
        xy = base + shifts[layer % 3]
        xy = xy[np.hypot(xy[:, 0], xy[:, 1]) <= rmax]
        z = np.full((xy.shape[0], 1), radius + 0.5 * (s - d) + layer * dz)
        out.append(np.hstack([xy, z]))
        have += xy.shape[0]
        layer += 1
        if layer > 100000:
            raise ValueError("container too narrow for one particle per layer")
    pts = np.vstack(out)[:count]
    pts += rng.uniform(-jitter * d, jitter * d, size=pts.shape) * np.array([1.0, 1.0, 0.5])
    return pts


def _soft(model: Model, factor: float, restitution: float) -> Model:
    beta = damping_ratio(restitution, "calibrated")
    pp = PairLaw(model.pp.e_eff * factor, model.pp.g_eff * factor, beta, model.pp.mu_s, model.pp.mu_r)
    pw = PairLaw(model.pw.e_eff * factor, model.pw.g_eff * factor, beta, model.pw.mu_s, model.pw.mu_r)
    # the run's own time step may be as coarse as the paper's 0.94 t_R; a heavily damped
    # settle needs a margin on the explicit stability bound, so it uses 0.2 t_R
    dt = 0.2 * rayleigh_time(float(model.radius.min()), model.particle, model.stiffness_scale * factor)
    return replace(model, pp=pp, pw=pw, time_step=dt)


def bed_key(model: Model, seed: int, *, tolerance: float, max_time: float) -> str:
    """Cache key of the bed :func:`settled_bed` makes: everything that shapes it.

    The settling tolerance and time budget are in it because they decide where settling stops
    (a bed stopped early is a different bed); version 2 added them.
    """
    blob = {
        "radius": hashlib.sha256(np.ascontiguousarray(model.radius).tobytes()).hexdigest(),
        "container": [model.container.inner_radius, model.container.inner_height],
        "particle": [model.particle.density, model.particle.youngs_modulus, model.particle.poisson_ratio],
        "pp": [model.pp.e_eff, model.pp.g_eff, model.pp.mu_s, model.pp.mu_r],
        "pw": [model.pw.e_eff, model.pw.g_eff, model.pw.mu_s, model.pw.mu_r],
        "gravity": model.gravity, "seed": seed,
        "settle": {"tolerance": float(tolerance), "max_time": float(max_time)},
        "version": 2,
    }
    return hashlib.sha256(json.dumps(blob, sort_keys=True).encode()).hexdigest()[:20]


def settle(model: Model, positions: np.ndarray, *, tolerance: float = 1e-5, max_time: float = 0.5,
           progress=None) -> tuple[np.ndarray, dict]:
    """Let a bed come to rest under gravity with the container held still.

    Returns the settled positions and a report (times, final kinetic-energy ratio).
    """
    from .simulation import Simulation  # a Warp import, only when settling is needed

    still = replace(model, drive=Drive(0.0, 0.0), container=replace(model.container, lid=False))
    m_mean = float(model.mass.mean())
    d_mean = 2.0 * float(model.radius.mean())
    scale = m_mean * model.gravity * d_mean if model.gravity > 0 else 1.0
    report = {}
    x = np.asarray(positions, dtype=np.float64)
    # the stiff phase starts from overlaps ~20x too large; quenching (zeroing velocities
    # every 0.5 ms) drains the released elastic energy far faster than contact damping
    phases = (("soft", _soft(still, 0.01, 0.3), max_time, 2e-3, False),
              ("stiff", _soft(still, 1.0, 0.3), max(0.02, 0.1 * max_time), 5e-4, True))
    for phase, mdl, budget, every, quench in phases:
        sim = Simulation(mdl, x)
        chunk = max(2, int(round(every / mdl.time_step)))
        ratio = math.inf
        while sim.time < budget:
            sim.run(chunk - 1)
            sim.step(record=True)
            s = sim.sample()
            ke = s["kinetic_translational"] + s["kinetic_rotational"]
            ratio = ke / max(sim.n, 1) / scale
            if progress is not None:
                progress(phase, sim.time, ratio)
            if ratio < tolerance and (sim.time > 0.01 or quench):
                break
            if quench:
                sim.quench()
        x = s["x"]
        report[phase] = {"time": sim.time, "ke_ratio": ratio, "steps": sim.step_count}
    report["quiescent"] = bool(report["stiff"]["ke_ratio"] < tolerance)
    return x, report


def settled_bed(model: Model, seed: int, *, cache_dir: str | os.PathLike | None = ".cache/beds",
                tolerance: float = 1e-5, max_time: float = 0.5, progress=None) -> tuple[np.ndarray, dict]:
    """A settled bed for this model, from the cache when a quiescent one is there.

    The report's ``quiescent`` says whether the bed came to rest; only one that did is stored.
    """
    key = bed_key(model, seed, tolerance=tolerance, max_time=max_time)
    path = Path(cache_dir) / f"{key}.npz" if cache_dir else None
    if path is not None and path.exists():
        with np.load(path, allow_pickle=False) as f:
            positions, report = f["positions"], json.loads(str(f["report"]))
        if report.get("quiescent"):  # never reuse a bed that did not come to rest, whoever stored it
            return positions, {"cached": str(path), **report}
    r = float(model.radius.mean())
    x0 = lattice_positions(model.count, r, model.container, seed)
    x, report = settle(model, x0, tolerance=tolerance, max_time=max_time, progress=progress)
    if path is not None and report["quiescent"]:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp.npz")
        os.close(fd)
        np.savez(tmp, positions=x, report=json.dumps(report))
        os.replace(tmp, path)  # atomic: a half-written bed never looks cached
    report["cached"] = None
    return x, report


def read_packing(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """Positions (N,3) and radii (N,) from a CSV with header columns x, y, z, radius (m)."""
    data = np.genfromtxt(path, delimiter=",", names=True, dtype=np.float64)
    names = [n.lower() for n in data.dtype.names]
    cols = {n: data.dtype.names[k] for k, n in enumerate(names)}
    missing = [c for c in ("x", "y", "z", "radius") if c not in cols]
    if missing:
        raise ValueError(f"packing file {path}: missing columns {missing}")
    pos = np.stack([np.atleast_1d(data[cols[c]]) for c in ("x", "y", "z")], axis=1)
    return pos, np.atleast_1d(data[cols["radius"]]).astype(np.float64)
