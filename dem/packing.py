"""Initial packings: place N spheres in the container and settle them under gravity, or read them.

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

Compaction
----------
A settled bed is loose: driven below lift-off (Γ 0.8) its centre of mass keeps sinking (the
paper's 17k bed 174 µm in 40 periods at the fast preset, a 300-ball bed 184 µm in 30), and
its stored energy with it, so no transient test passes. :func:`compact` (a case's
``dem.compaction = "taps"``) prepares it as the compaction literature does (Knight et al. 1995,
Nowak et al. 1998: under taps a bed compacts logarithmically slowly; lowering the tap intensity
step by step, annealing, gives the densest reproducible state): ``taps`` sine cycles of the
container at 50 Hz, back to back, their Γ falling geometrically from ``gamma`` (3 by default)
to 0.4, with the bed's own restitution and lid, at contacts softened 100× more than the run's
(the settle's soft phase, 0.5 Rayleigh times a step); then :func:`settle` again, its stiff
phase allowed the whole settle time. Measured on 300 steel balls of 2 mm in a 12 mm cup at the
fast preset (CoM: centre-of-mass height; φ the packing fraction of a level bed with that CoM):

========================  =======  ===========  ==================================
bed                       φ        CoM, mm      CoM change over 30 periods at Γ 0.8
========================  =======  ===========  ==================================
settled                   0.503    11.055       −184 µm (sinking throughout)
30 taps, Γ 3 → 0.4        0.542    10.247       +5 µm (rises 13 µm, then still)
30 taps, all at Γ 3       0.562    9.882        −32 µm (still sinking)
60 taps, Γ 3 → 0.4        0.553    10.052       +47 µm (not at rest after 0.3 s)
========================  =======  ===========  ==================================

Taps at a constant Γ 3 pack denser but leave a bed that sinks again below lift-off; the
annealed 30 are the default. Their cost on that bed: 2.7 CPU-s of taps and 13 CPU-s of the
second settle, whose stiff phase (0.2 s there) is the dearer part; docs/compaction.md gives the
cost on the paper's bed. The compacted bed is cached under a key with every tap parameter in it
(:func:`bed_key`), starting from the settled bed (itself cached); without compaction the key
and the bed are what they were before compaction existed. Like any bed, a compacted one is
cached only when it came to rest: on a 2000-ball bed of the paper's depth the second settle
ended its 0.3 s at 2.1e-5 m g d per ball (tolerance 1e-5), 158 of the 173 CPU-s the compaction
took, so that bed is made again by every run that asks for it (docs/compaction.md).

Packing files (:func:`load_packing`, :func:`read_packing`) are the one reader of beds given as
CSV, used by both ``graindamp check`` (through coupling.case.resolve) and ``run``. The format:

- UTF-8 text; a byte-order mark at the start is allowed (spreadsheets write one).
- Blank lines, and lines whose first character other than a space is ``#``, are skipped
  wherever they are.
- The first other line is the header: it names the columns ``x``, ``y``, ``z`` and ``radius``
  (m; any order, any letter case, spaces around names ignored). Other columns (an id, a
  velocity) are allowed and ignored.
- Every further line is one ball, with as many cells as the header has columns; x, y, z and
  radius must be finite numbers and radius > 0.
- At most :data:`MAX_PACKING_COUNT` balls and :data:`MAX_PACKING_BYTES` bytes; only a regular
  file is read (never a FIFO or a device: see dem.files).
- No two balls may overlap by more than :data:`PACKING_OVERLAP_TOLERANCE` of the smaller
  radius (beds exported from a DEM code overlap by nanometres; half-overlapping balls would
  start the run with a large elastic energy that the ledger books as input).

Where the balls are relative to the container is the caller's to check (coupling.case.resolve).
"""

from array import array
import csv
from dataclasses import dataclass, replace
import hashlib
import json
import math
import os
from pathlib import Path
import tempfile

import numpy as np

from .files import read_regular_file
from .model import Container, Drive, Model, PairLaw, rayleigh_time
from .restitution import damping_ratio

PACKING_COLUMNS = ("x", "y", "z", "radius")
MAX_PACKING_COUNT = 2_000_000       # balls in a packing file: over 100x the 17 048 of the paper's bed
# a full-precision row is under 100 bytes, so 2 M balls fit with room for comments and extra columns
MAX_PACKING_BYTES = 256 * 2**20
PACKING_OVERLAP_TOLERANCE = 1e-3    # largest pair overlap allowed, as a fraction of the smaller radius
# compaction (module docstring): the taps' fixed parameters
COMPACTION_FINAL_GAMMA = 0.4        # last tap's Γ: below the paper's lowest state (0.8)
COMPACTION_FREQUENCY = 50.0         # Hz
COMPACTION_SOFTENING = 0.01         # contact stiffness during the taps, times the run's (the settle's soft phase)
COMPACTION_STEP = 0.5               # time step of the taps, Rayleigh times of the softened contacts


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


def _soft(model: Model, factor: float, restitution: float | None) -> Model:
    """Contacts softened by ``factor`` with the damping of ``restitution`` (None: the model's own)."""
    beta = damping_ratio(restitution, "calibrated") if restitution is not None else None
    pp = PairLaw(model.pp.e_eff * factor, model.pp.g_eff * factor, model.pp.beta if beta is None else beta,
                 model.pp.mu_s, model.pp.mu_r)
    pw = PairLaw(model.pw.e_eff * factor, model.pw.g_eff * factor, model.pw.beta if beta is None else beta,
                 model.pw.mu_s, model.pw.mu_r)
    # the run's own time step may be as coarse as the paper's 0.94 t_R; a heavily damped
    # settle needs a margin on the explicit stability bound, so it uses 0.2 t_R
    dt = 0.2 * rayleigh_time(float(model.radius.min()), model.particle, model.stiffness_scale * factor)
    return replace(model, pp=pp, pw=pw, time_step=dt)


@dataclass(frozen=True)
class Compaction:
    """Annealed taps (module docstring, "Compaction"): ``taps`` sine cycles of the container at
    ``frequency``, back to back, their Γ = A ω²/g falling geometrically from ``gamma`` to
    ``final_gamma``. No taps: no compaction."""

    taps: int = 0
    gamma: float = 3.0
    final_gamma: float = COMPACTION_FINAL_GAMMA
    frequency: float = COMPACTION_FREQUENCY

    def gammas(self) -> np.ndarray:
        """Γ of each tap."""
        if self.taps == 1:
            return np.array([float(self.gamma)])
        return float(self.gamma) * (self.final_gamma / self.gamma) ** (np.arange(self.taps) / (self.taps - 1))

    def as_dict(self) -> dict:
        return {"taps": int(self.taps), "gamma": float(self.gamma), "final_gamma": float(self.final_gamma),
                "frequency": float(self.frequency)}


@dataclass(frozen=True)
class TapDrive:
    """Container motion of a tap sequence: z = A_k sin(ω t) in cycle k, at rest after the last.

    Duck-types :class:`~dem.model.Drive` for the Simulation. The displacement is continuous (each
    cycle starts and ends at z = 0); the velocity steps by (A_k − A_{k+1}) ω between cycles, a
    few per cent of A ω with geometric steps, which the preparation does not book."""

    frequency: float
    amplitudes: tuple

    @property
    def amplitude(self) -> float:  # the largest, for the Simulation's escape and wall messages
        return float(max(self.amplitudes))

    @property
    def omega(self) -> float:
        return 2.0 * math.pi * self.frequency

    def _a(self, t: float) -> float:
        k = int(math.floor(t * self.frequency))
        return self.amplitudes[k] if 0 <= k < len(self.amplitudes) else 0.0

    def position(self, t: float) -> float:
        return self._a(t) * math.sin(self.omega * t)

    def velocity(self, t: float) -> float:
        return self._a(t) * self.omega * math.cos(self.omega * t)

    def acceleration(self, t: float) -> float:
        return -self._a(t) * self.omega**2 * math.sin(self.omega * t)


def bed_metrics(model: Model, x: np.ndarray) -> dict:
    """Centre-of-mass height above the bottom (m) and the packing fraction it implies,
    φ = Σ V_ball / (π R² · 2 z̄): the fraction of a level, uniform bed of the same mass centre."""
    m = model.mass
    z_cm = float((m * x[:, 2]).sum() / m.sum())
    volume = float((4.0 / 3.0 * math.pi * model.radius**3).sum())
    area = math.pi * model.container.inner_radius**2
    return {"com_height": z_cm, "packing_fraction": volume / (area * 2.0 * z_cm) if z_cm > 0 else math.nan}


def tap(model: Model, positions: np.ndarray, compaction: Compaction, *, progress=None,
        on_tap=None) -> tuple[np.ndarray, dict]:
    """Shake a settled bed with the taps of ``compaction`` at contacts softened
    COMPACTION_SOFTENING× (the bed's own restitution, COMPACTION_STEP Rayleigh times a step).

    ``on_tap(k, positions)`` after each tap. Returns the positions at the end of the last and a
    report (Γ of the first and last tap, steps)."""
    from .simulation import Simulation  # a Warp import, only when compacting

    g = model.gravity
    omega = 2.0 * math.pi * compaction.frequency
    gammas = compaction.gammas()
    amps = tuple(float(gm * g / omega**2) for gm in gammas)
    soft = _soft(model, COMPACTION_SOFTENING, None)
    dt = COMPACTION_STEP * rayleigh_time(float(model.radius.min()), model.particle,
                                         model.stiffness_scale * COMPACTION_SOFTENING)
    per = max(1, int(round(1.0 / (compaction.frequency * dt))))
    dt = 1.0 / (compaction.frequency * per)  # a whole number of steps per tap
    mdl = replace(soft, drive=TapDrive(compaction.frequency, amps), time_step=dt)
    sim = Simulation(mdl, positions)
    for k in range(len(amps)):
        sim.run(per - 1)
        sim.step(record=True)
        s = sim.sample()
        if progress is not None:
            progress("taps", sim.time, float(gammas[k]))
        if on_tap is not None:
            on_tap(k, s.x)
    return s.x, {"taps": len(amps), "gamma_first": float(gammas[0]), "gamma_last": float(gammas[-1]),
                 "frequency": float(compaction.frequency), "steps": sim.step_count, "time_step": dt}


def compact(model: Model, positions: np.ndarray, compaction: Compaction, *, tolerance: float = 1e-5,
            max_time: float = 0.5, progress=None) -> tuple[np.ndarray, dict]:
    """Tap a settled bed (:func:`tap`), then settle it again (:func:`settle`): the compacted bed
    and a report of the settle's, with ``compaction`` (the taps, the centre-of-mass height and
    packing fraction before and after, the CPU seconds the taps and the settle took)."""
    import time as _time

    before = bed_metrics(model, positions)
    c0 = _time.process_time()
    x, taps = tap(model, positions, compaction, progress=progress)
    c1 = _time.process_time()
    # a tapped bed carries the softened contacts' overlaps, as a fresh one does, but came to them
    # shaken: measured on 300 balls, its stiff phase needed more than the 0.06 s a 0.3 s settle
    # gives it (5.6e-5 m g d left), so it gets the whole settle budget (it stops when at rest)
    x, report = settle(model, x, tolerance=tolerance, max_time=max_time, stiff_time=max_time, progress=progress)
    c2 = _time.process_time()
    after = bed_metrics(model, x)
    report["compaction"] = {**taps, "before": before, "after": after,
                            "com_drop": before["com_height"] - after["com_height"],
                            "cpu_taps": c1 - c0, "cpu_settle": c2 - c1}
    return x, report


def bed_key(model: Model, seed: int, *, tolerance: float, max_time: float,
            compaction: "Compaction | None" = None) -> str:
    """Cache key of the bed :func:`settled_bed` makes: everything that shapes it.

    The settling tolerance and time budget are in it because they decide where settling stops
    (a bed stopped early is a different bed); version 2 added them. A compaction adds its
    parameters, and air drag its law, density and viscosity; without them (no compaction or
    no taps, drag off) the key is the one beds had before either existed, so those beds stay
    valid.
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
    if model.air_drag != "off":
        # the air drags the balls as they settle; without drag the key is the one beds had
        # before air drag existed, so those beds stay valid
        blob["air"] = [model.air_drag, float(model.air_density), float(model.air_viscosity)]
    if compaction is not None and compaction.taps > 0:
        # the taps shake with the bed's own damping (beta) and the lid, which a settle ignores
        blob["compaction"] = {**compaction.as_dict(), "beta": [model.pp.beta, model.pw.beta],
                              "lid": bool(model.container.lid)}
    return hashlib.sha256(json.dumps(blob, sort_keys=True).encode()).hexdigest()[:20]


def settle(model: Model, positions: np.ndarray, *, tolerance: float = 1e-5, max_time: float = 0.5,
           stiff_time: float | None = None, progress=None) -> tuple[np.ndarray, dict]:
    """Let a bed come to rest under gravity with the container held still.

    ``stiff_time``: the stiff phase's budget (None: max(0.02, 0.2 max_time), see below).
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
    # every 0.5 ms) drains the released elastic energy far faster than contact damping. Its
    # budget is a fifth of the settle time: the paper's 17k bed at the fast preset's softened
    # contacts still had 2.5e-5 m g d per ball after the tenth it had before (30 ms), so it was
    # never quiescent, never cached, and every run settled it again (its decay, ~13 ms per
    # factor e, reaches 1e-5 in about 42 ms). A bed that comes to rest sooner stops there, so
    # beds that were quiescent before are unchanged.
    phases = (("soft", _soft(still, 0.01, 0.3), max_time, 2e-3, False),
              ("stiff", _soft(still, 1.0, 0.3), max(0.02, 0.2 * max_time) if stiff_time is None else stiff_time,
               5e-4, True))
    for phase, mdl, budget, every, quench in phases:
        sim = Simulation(mdl, x)
        chunk = max(2, int(round(every / mdl.time_step)))
        ratio = math.inf
        while sim.time < budget:
            sim.run(chunk - 1)
            sim.step(record=True)
            s = sim.sample()
            ke = s.kinetic_translational + s.kinetic_rotational
            ratio = ke / max(sim.n, 1) / scale
            if progress is not None:
                progress(phase, sim.time, ratio)
            if ratio < tolerance and (sim.time > 0.01 or quench):
                break
            if quench:
                sim.quench()
        x = s.x
        report[phase] = {"time": sim.time, "ke_ratio": ratio, "steps": sim.step_count}
    report["quiescent"] = bool(report["stiff"]["ke_ratio"] < tolerance)
    return x, report


def _load(path: Path | None):
    """The report and positions of a cached quiescent bed, or None."""
    if path is None or not path.exists():
        return None
    with np.load(path, allow_pickle=False) as f:
        positions, report = f["positions"], json.loads(str(f["report"]))
    if not report.get("quiescent"):  # never reuse a bed that did not come to rest, whoever stored it
        return None
    return positions, {"cached": str(path), **report}


def _store(path: Path | None, x: np.ndarray, report: dict) -> None:
    if path is None or not report["quiescent"]:
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp.npz")
    os.close(fd)
    np.savez(tmp, positions=x, report=json.dumps(report))
    os.replace(tmp, path)  # atomic: a half-written bed never looks cached


def settled_bed(model: Model, seed: int, *, cache_dir: str | os.PathLike | None = ".cache/beds",
                tolerance: float = 1e-5, max_time: float = 0.5, compaction: "Compaction | None" = None,
                progress=None) -> tuple[np.ndarray, dict]:
    """A settled bed for this model, from the cache when a quiescent one is there.

    With a ``compaction`` of one tap or more, the settled bed (itself from the cache when it
    is there) is then compacted (:func:`compact`) and the result cached under its own key.
    The report's ``quiescent`` says whether the bed came to rest; only one that did is stored.
    A compacted bed's report is its second settle's, with ``compaction`` (:func:`compact`) and
    ``settle`` (the settled bed's report) added; the run's manifest keeps it as ``settle``.
    """
    key = bed_key(model, seed, tolerance=tolerance, max_time=max_time, compaction=compaction)
    path = Path(cache_dir) / f"{key}.npz" if cache_dir else None
    hit = _load(path)
    if hit is not None:
        return hit
    if compaction is not None and compaction.taps > 0:
        x0, loose = settled_bed(model, seed, cache_dir=cache_dir, tolerance=tolerance, max_time=max_time,
                                progress=progress)
        x, report = compact(model, x0, compaction, tolerance=tolerance, max_time=max_time, progress=progress)
        report["settle"] = {k: v for k, v in loose.items() if k != "compaction"}
    else:
        r = float(model.radius.mean())
        x0 = lattice_positions(model.count, r, model.container, seed)
        x, report = settle(model, x0, tolerance=tolerance, max_time=max_time, progress=progress)
    _store(path, x, report)
    report["cached"] = None
    return x, report


# ---------------------------------------------------------------- packing files
class PackingError(ValueError):
    """A packing file that cannot be used; ``problem`` says why in one line, without the path."""

    def __init__(self, path, problem: str):
        self.path = str(path)
        self.problem = problem
        super().__init__(f"packing file {self.path}: {problem}")


@dataclass(frozen=True)
class Packing:
    """The balls of a packing file."""

    positions: np.ndarray  # (N, 3) m, container axis at x = y = 0, bottom at z = 0
    radius: np.ndarray     # (N,) m
    lines: np.ndarray      # (N,) line of the file each ball is on, for messages


def _header(row: list[str], line: int) -> list[int]:
    names = [c.strip().lower() for c in row]
    missing = [c for c in PACKING_COLUMNS if c not in names]
    if missing:
        raise ValueError(f"line {line}: the header must name columns x, y, z, radius (missing: {', '.join(missing)})")
    for c in PACKING_COLUMNS:
        if names.count(c) > 1:
            raise ValueError(f"line {line}: column {c!r} appears twice in the header")
    return [names.index(c) for c in PACKING_COLUMNS]


def _ball(row: list[str], line: int, columns: list[int], width: int) -> list[float]:
    if len(row) != width:
        raise ValueError(f"line {line}: {len(row)} values, but the header names {width} columns")
    vals = []
    for name, idx in zip(PACKING_COLUMNS, columns):
        cell = row[idx].strip()
        try:
            x = float(cell)
        except ValueError:
            raise ValueError(f"line {line}: {name} = {cell!r} is not a number") from None
        if not math.isfinite(x):
            raise ValueError(f"line {line}: {name} = {cell!r} is not finite")
        vals.append(x)
    if not vals[3] > 0:
        raise ValueError(f"line {line}: radius = {vals[3]!r} must be > 0 (m)")
    return vals


def _records(text: str, where: list[int]):
    """The lines that are not blank or comments; ``where[0]`` follows the line number."""
    for number, raw in enumerate(text.split("\n"), 1):
        raw = raw.rstrip("\r")
        # comments are dropped before the CSV reader sees them, so a quote in one cannot
        # open a quoted cell that swallows the lines after it
        if raw.strip() and not raw.lstrip().startswith("#"):
            where[0] = number
            yield raw


def parse_packing(text: str) -> tuple[np.ndarray, np.ndarray]:
    """Line numbers (N,) and x, y, z, radius (N, 4) of packing CSV text (format: module docstring).

    Raises ValueError naming the line for anything that is not that format.
    """
    where = [0]
    columns, width, lines = None, 0, []
    balls = array("d")  # flat x, y, z, radius: 32 bytes a ball, not ~200 as a list of floats
    try:
        for row in csv.reader(_records(text, where)):
            line = where[0]
            if all(not c.strip() for c in row):
                continue
            if columns is None:
                columns, width = _header(row, line), len(row)
                continue
            if len(lines) == MAX_PACKING_COUNT:
                raise ValueError(f"more than {MAX_PACKING_COUNT} particles (the most a packing file may hold)")
            balls.extend(_ball(row, line, columns, width))
            lines.append(line)
    except csv.Error as exc:
        raise ValueError(f"line {where[0]}: not valid CSV: {exc}") from None
    if columns is None:
        raise ValueError("empty packing file: expected a header x, y, z, radius and one row per particle")
    if not lines:
        raise ValueError("the packing file has a header but no particles")
    return np.array(lines, dtype=np.int64), np.frombuffer(balls, dtype=np.float64).reshape(-1, 4).copy()


# positions are float64: beyond 1e11 smallest radii from the origin their spacing exceeds
# 2e-5 of that radius, too coarse to tell an overlap of PACKING_OVERLAP_TOLERANCE
_MAX_REACH_IN_RADII = 1e11
# balls per range search: with at most ~800 candidates a ball (see _overlaps) a search holds
# at most ~300 MB of pairs, however the balls of a bad file overlap
_CHUNK_BALLS = 16384


def _relative_overlap(u: np.ndarray, s: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    d = np.linalg.norm(u[i] - u[j], axis=1)
    return (s[i] + s[j] - d) / np.minimum(s[i], s[j])


def _shared_cell(u: np.ndarray, side: float) -> tuple[int, int] | None:
    """Two points (indices into u) in one cube of the grid of spacing ``side``, or None."""
    c = np.floor(u / side).astype(np.int64)
    c -= c.min(axis=0)
    span = c.max(axis=0) + 1
    if float(span[0]) * float(span[1]) * float(span[2]) < 2.0**62:
        key = (c[:, 0] * span[1] + c[:, 1]) * span[2] + c[:, 2]
        order = np.argsort(key, kind="stable")
        same = key[order][1:] == key[order][:-1]
    else:  # a cloud too wide for one integer key per cell
        order = np.lexsort(c.T[::-1])
        same = np.all(c[order][1:] == c[order][:-1], axis=1)
    if not same.any():
        return None
    k = int(np.argmax(same))
    return int(order[k]), int(order[k + 1])


def _overlaps(u: np.ndarray, s: np.ndarray, tolerance: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs (i, j, overlap / smaller radius) overlapping by more than ``tolerance``: the first
    ones found (empty when there are none). ``u`` and ``s`` are in units of the smallest radius.

    Balls are grouped by octave of radius (radii within a factor 2). Two balls of one group in
    one cube of side the group's smallest radius are at most sqrt(3) of it apart, so they
    overlap by at least (2 - sqrt(3)) / 2 = 0.13 of the smaller radius: a sort of cell keys finds
    such a pair at once. Otherwise a group has at most one ball per cube, and a range search
    out to the sum of two groups' largest radii (at most 4 cube sides) finds at most ~800
    candidates per ball, whatever the spread of sizes: searched in chunks of balls, stopping at
    the first chunk with an overlap, the work and memory stay bounded even for a bed of
    coincident balls, on which a plain k-d tree search takes O(N^2).
    """
    from scipy.spatial import cKDTree

    assert tolerance < 0.13  # the shared-cell argument above
    octave = np.floor(np.log2(s.max() / s)).astype(np.int64)
    groups = [np.flatnonzero(octave == k) for k in np.unique(octave)]
    for g in groups:
        pair = _shared_cell(u[g], float(s[g].min()))
        if pair is not None:
            i, j = np.array([g[pair[0]]]), np.array([g[pair[1]]])
            return i, j, _relative_overlap(u, s, i, j)
    trees = [cKDTree(u[g]) for g in groups]
    for a, (ga, ta) in enumerate(zip(groups, trees)):
        for gb in groups[a:]:  # gb: balls no larger than those of ga
            reach = float(s[ga].max() + s[gb].max() - tolerance * s[gb].min())  # no farther than an overlap
            for start in range(0, len(gb), _CHUNK_BALLS):
                chunk = gb[start:start + _CHUNK_BALLS]
                p = ta.sparse_distance_matrix(cKDTree(u[chunk]), reach, output_type="ndarray")
                i, j = ga[p["i"]], chunk[p["j"]]
                i, j = i[i != j], j[i != j]
                rel = _relative_overlap(u, s, i, j)
                if np.any(rel > tolerance):
                    keep = rel > tolerance
                    return i[keep], j[keep], rel[keep]
    return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)


def check_overlaps(packing: Packing, tolerance: float = PACKING_OVERLAP_TOLERANCE) -> None:
    """Raise ValueError when two balls overlap by more than ``tolerance`` of the smaller radius."""
    x, r = packing.positions, packing.radius
    if len(r) < 2:
        return
    r_min = float(r.min())
    far = float(np.abs(x).max())
    if far > _MAX_REACH_IN_RADII * r_min:
        raise ValueError(f"a coordinate of {far:g} m is more than {_MAX_REACH_IN_RADII:g} times the smallest radius "
                         f"{r_min:g} m from the origin: float64 positions cannot resolve that ball's contacts")
    i, j, rel = _overlaps(x / r_min, r / r_min, tolerance)
    if len(rel):
        w = int(np.argmax(rel))
        a, b = sorted((int(packing.lines[i[w]]), int(packing.lines[j[w]])))
        raise ValueError(f"the balls on lines {a} and {b} overlap by {rel[w]:.3g} of the smaller radius "
                         f"(at most {tolerance:g} is allowed)")


def load_packing(path: str | os.PathLike) -> Packing:
    """The balls of a packing file (format: module docstring); PackingError when unusable."""
    try:
        text = read_regular_file(path, MAX_PACKING_BYTES).decode("utf-8-sig")
    except UnicodeDecodeError:
        raise PackingError(path, "is not UTF-8 text") from None
    except ValueError as exc:
        raise PackingError(path, str(exc)) from None
    try:
        lines, balls = parse_packing(text)
        packing = Packing(positions=balls[:, :3].copy(), radius=balls[:, 3].copy(), lines=lines)
        check_overlaps(packing)
    except ValueError as exc:
        raise PackingError(path, str(exc)) from None
    return packing


def read_packing(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """Positions (N, 3) and radii (N,) of a packing file (m); PackingError when unusable."""
    packing = load_packing(path)
    return packing.positions, packing.radius
