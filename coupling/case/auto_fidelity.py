"""``case.fidelity = "auto"``: the DEM knobs chosen per scene from a predicted input-power error.

For each rung of a small ladder (``stiffness_scale`` in :data:`SCALES`, ``time_step_fraction``
in :data:`FRACTIONS`) :func:`predict` gives the relative error of the mean input power against
real stiffness at a fine step, as the sum of two terms; :func:`choose` takes the rung with the
longest time step (the fewest steps: the cheapest) whose prediction is ≤ the target
(``fidelity.target_error``, default 2 %).

1. Restitution. The rebound of a step-integrated Hertz impact is off the requested e by an
   amount that depends only on e and the steps the contact lasts (docs/stability.md, table A,
   measured by bench/stability.py; ``data/restitution_steps.json`` holds that table, written by
   ``bench/fidelity_auto.py --part data``). The steps are t_c / dt for a particle–particle
   impact at v = 2 A ω (Hertz t_c, :func:`~coupling.case.formulas.hertz_contact_time`, softened
   E). The error read from the table is the worst one measured at the next coarser measured
   step count, at the next lower measured e (both make it larger). It is taken 1:1 as the
   relative input-power error (an assumption; docs/fidelity_auto.md checks it against the
   time-step rows of docs/fidelity.md).
2. The bed's contact resonance. A column of N layers of balls of mass m, each resting on the one
   below through a Hertz contact at its static load (the weight i m g of the i balls above the
   contact; the bottom one a particle–wall contact under N m g), has the linearised stiffness
   k_i = dF/dδ = (3/2) C^(2/3) F_i^(1/3), C = (4/3) E* √R*. The lowest axial frequency of that
   chain (tridiagonal eigenproblem, scipy) is f_bed. Softening multiplies every E* by s, so
   every k_i by s^(2/3) and f_bed by s^(1/3). The layer count is the bed's count over a
   hexagonal monolayer of the container's floor, rounded up (more layers: a lower f_bed).
   A softened rung must keep f_bed ≥ :data:`RATIO` f; above it the softening error is the
   quasi-static one of a base-driven oscillator, A_res ((f / f_bed(s))² − (f / f_bed(1))²),
   zero at real stiffness (the reference), with A_res from one measured point. Real stiffness
   is always allowed: a bed whose own resonance is near the drive is physics, not error.
   RATIO and A_res hold only on beds no deeper than the calibration bed (:data:`DEPTH_LIMIT`
   layers): on the paper's 15-layer bed a rung that RATIO allows was measured far beyond the
   target (:data:`PAPER_BED_POINTS`), so deeper beds get no softened rung at any target.
   :func:`calibration` states which measured points set RATIO, A_res and the depth limit, and
   which check them.
3. The sound stage. With acoustic on, a rung's sound sample step (one DEM step of contact time,
   dt s^(2/5), coupling.stages.sound.sample_plan) must resolve acoustic.f_max and, for the
   field method, the k-Wave Courant bound of the sound knobs the rung gets: those of the nearest
   preset (:func:`nearest_preset`, in log stiffness and log step), unless the case gives them.
   The sound knobs do not change the DEM, so they do not change the input power.

Cost: the steps per simulated second scale as 1 / dt, dt = fraction × t_R(s), t_R ∝ s^(-1/2)
(dem.model.rayleigh_time); :attr:`Prediction.cost` is a rung's step count over standard's.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np
from scipy.linalg import eigh_tridiagonal

from coupling.case.formulas import SOUND_CFL, SOUND_SPEED_AIR, hertz_contact_time
from coupling.case.materials import BUILTIN_MATERIALS
from coupling.case.presets import ACOUSTIC_PRESETS, FIDELITY_PRESETS
from coupling.case.schema import DEFAULT_TARGET_ERROR
from dem.model import Elastic, effective_moduli, rayleigh_time

__all__ = ["SCALES", "FRACTIONS", "DEFAULT_TARGET", "RATIO", "DEPTH_LIMIT", "PAPER_BED_POINTS", "Scene", "Prediction", "Choice", "bed_layers",
           "bed_frequency", "impact_speed", "softening_refused", "restitution_error", "resonance_error", "predict", "choose",
           "nearest_preset", "calibration", "scene_of", "summary_lines"]

SCALES = (0.01, 0.03, 0.1, 0.3, 1.0)
FRACTIONS = (0.5, 0.35, 0.2)
DEFAULT_TARGET = DEFAULT_TARGET_ERROR
TABLE = Path(__file__).with_name("data") / "restitution_steps.json"
# the table prints 3 decimals: 0.000 is an error below this
TABLE_RESOLUTION = 5e-4

# The measured points (docs/fidelity.md, regenerated 2026-12-17 at 1ae0f0c): the quickstart bed
# (2000 balls of 2 mm steel_304 in the paper's Φ72 mm PMMA cup, 5 + 10 periods), stiffness
# softened alone at dt 0.1 t_R(soft), input-power error against real stiffness at 0.1 t_R.
# (state, f Hz, Γ, stiffness_scale, measured error, role)
CALIBRATION_POINTS = (
    ("e", 100.0, 6.0, 0.01, 0.019, "sets R (the lowest f_bed / f measured within 2 %) and A_res"),
    ("b", 250.0, 1.2, 0.1, 0.17, "bounds R from below (the highest f_bed / f measured beyond 2 %)"),
    ("b", 250.0, 1.2, 0.01, 0.32, "checks: below R, refused"),
    ("e", 100.0, 6.0, 0.1, 0.00033, "checks: above R, predicted by A_res (noise floor of that row: 0.58 %)"),
)
CALIBRATION_BED = {"count": 2000, "diameter": 2.0e-3, "inner_radius": 36.0e-3}
# The paper's 557 g bed (17 048 balls of 2 mm steel_304, same cup, 15 layers by bed_layers),
# state e's drive: ⟨P_in⟩ of the softened rung against standard (real stiffness, 0.2 t_R; 24 + 60
# periods, converged), from bench/energy_distribution.py's runs (docs/fidelity_auto.md, "Checks on
# the paper's bed"; the 0.3 run read from its checkpoint at 23 + 76 periods: ±5.8 % its own
# interval, ±6.8 % with standard's).
# (state, f Hz, Γ, stiffness_scale, time_step_fraction, measured error, role)
PAPER_BED_POINTS = (
    ("e", 100.0, 6.0, 0.01, 0.5, 0.312, "checks: below R, refused"),
    ("e", 100.0, 6.0, 0.3, 0.5, 0.106, "sets the depth limit: R allows this rung, and it is beyond 2 %"),
)
PAPER_BED = {"count": 17048, "diameter": 2.0e-3, "inner_radius": 36.0e-3}


@dataclass(frozen=True)
class Scene:
    """What the error model reads from a case."""

    diameter: float             # m
    particle: Elastic
    wall: Elastic
    count: int
    inner_radius: float         # m
    frequency: float            # Hz
    amplitude: float            # m
    gravity: float              # m/s²
    restitution: float          # particle–particle e
    acoustic: bool = False
    f_max: float = 150e3        # Hz
    acoustic_given: dict = field(default_factory=dict)   # explicit [acoustic] method / grid_spacing


@dataclass(frozen=True)
class Prediction:
    stiffness_scale: float
    time_step_fraction: float
    time_step: float            # s
    f_bed: float                # Hz, at this stiffness
    ratio: float                # f_bed / f
    impact_speed: float         # m/s, 2 A ω
    steps_per_contact: float
    restitution_error: float
    resonance_error: float      # inf: below RATIO
    error: float                # predicted relative input-power error
    cost: float                 # steps over standard's
    preset: str                 # the nearest preset: its skin and sound knobs
    sound_ok: bool
    why_not: str = ""           # "" when admissible


@dataclass(frozen=True)
class Choice:
    target: float
    chosen: Prediction
    met: bool                   # False: no rung met the target; the most accurate one was taken
    rungs: tuple = ()
    softening_refused: str = ""  # why the bed gets no softened rung (softening_refused)

    @property
    def dem_knobs(self) -> dict:
        p = self.chosen
        return {"time_step_fraction": p.time_step_fraction, "stiffness_scale": p.stiffness_scale,
                "skin": FIDELITY_PRESETS[p.preset]["skin"]}

    @property
    def acoustic_knobs(self) -> dict:
        return dict(ACOUSTIC_PRESETS[self.chosen.preset])

    def record(self) -> dict:
        """What manifest.json and ``check`` show."""
        p = asdict(self.chosen)
        p = {k: (v if not (isinstance(v, float) and not math.isfinite(v)) else str(v)) for k, v in p.items()}
        return {"target_error": self.target, "met": self.met, "ratio_required": RATIO, **p,
                "softening_refused": self.softening_refused,
                "acoustic_knobs_from": p["preset"], "model": "coupling.case.auto_fidelity (docs/fidelity_auto.md)"}

    def summary(self) -> list[str]:
        return summary_lines(self.record())


def summary_lines(record: dict) -> list[str]:
    """Two lines from :meth:`Choice.record`: what was chosen and why (``graindamp check``)."""
    r = record
    target = 100 * r["target_error"]
    met = f"≤ target {target:g} %" if r["met"] else f"above the target {target:g} %: no rung meets it"
    res = (f"real stiffness: no softening error" + (f" (softer contacts refused: {r['softening_refused']})"
                                                      if r.get("softening_refused") else "")
           if r["stiffness_scale"] == 1.0 else
           f"contact resonance {r['f_bed']:.4g} Hz = {r['ratio']:.3g} f (needs ≥ {r['ratio_required']:.3g} f): "
           f"{100 * float(r['resonance_error']):.2g} %")
    return [f"stiffness_scale {r['stiffness_scale']:g}, dt {r['time_step_fraction']:.3g} t_R, sound knobs of "
            f"{r['preset']}: predicted input-power error {100 * float(r['error']):.2g} % {met}, "
            f"{r['cost']:.2g}x standard's steps",
            f"{res}; restitution {100 * float(r['restitution_error']):.2g} % off at {r['steps_per_contact']:.3g} "
            f"steps per contact of a {r['impact_speed']:.2g} m/s impact (docs/fidelity_auto.md)"]


def bed_layers(count: int, diameter: float, inner_radius: float) -> int:
    """Layers of the bed: the count over a hexagonal monolayer of the floor, rounded up."""
    per_layer = max(1, math.floor(math.pi * inner_radius**2 / (0.5 * math.sqrt(3.0) * diameter**2)))
    return max(1, math.ceil(count / per_layer))


def bed_frequency(scene: Scene, stiffness_scale: float) -> float:
    """Lowest axial frequency of the bed's column on its linearised Hertz contacts, Hz."""
    n = bed_layers(scene.count, scene.diameter, scene.inner_radius)
    r = 0.5 * scene.diameter
    m = scene.particle.density * math.pi / 6.0 * scene.diameter**3
    if not scene.gravity > 0:
        return 0.0  # no static load: a Hertz contact has no stiffness at zero overlap
    e_pp, _ = effective_moduli(scene.particle, scene.particle, stiffness_scale)
    e_pw, _ = effective_moduli(scene.particle, scene.wall, stiffness_scale)

    def k(load, e_eff, r_eff):  # dF/dδ of F = C δ^(3/2) at F = load
        c = 4.0 / 3.0 * e_eff * math.sqrt(r_eff)
        return 1.5 * c ** (2.0 / 3.0) * load ** (1.0 / 3.0)

    # spring i below ball i (0 = top): particle–particle under (i+1) m g, the last on the floor
    springs = np.array([k((i + 1) * m * scene.gravity, e_pp, 0.5 * r) for i in range(n - 1)]
                       + [k(n * m * scene.gravity, e_pw, r)])
    diag = springs.copy()
    diag[1:] += springs[:-1]
    w2 = eigh_tridiagonal(diag / m, -springs[:-1] / m, eigvals_only=True, select="i", select_range=(0, 0))
    return math.sqrt(max(float(w2[0]), 0.0)) / (2.0 * math.pi)


def impact_speed(scene: Scene) -> float:
    """Relative speed of a hard impact in the driven bed: twice the floor's peak speed, 2 A ω."""
    return 2.0 * scene.amplitude * 2.0 * math.pi * scene.frequency


@lru_cache(maxsize=1)
def _table() -> dict:
    data = json.loads(TABLE.read_text())
    return {float(e): sorted((float(n), float(x)) for n, x in pts) for e, pts in data["points"].items()}


def restitution_error(steps: float, restitution: float) -> float:
    """Relative rebound error |e_realised / e - 1| at this many steps per contact (measured table;
    inf below the fewest steps measured)."""
    table = _table()
    rows = sorted(table)
    below = [e for e in rows if e <= restitution]
    pts = table[below[-1] if below else rows[0]]
    n = np.array([p[0] for p in pts])
    err = np.maximum.accumulate(np.array([p[1] for p in pts])[::-1])[::-1]  # worst at ≥ n steps
    i = np.searchsorted(n, steps, side="right") - 1
    return float("inf") if i < 0 else max(float(err[i]), TABLE_RESOLUTION)


def _ratio_and_amplitude(bed_scene) -> tuple[float, float, float]:
    """(RATIO, A_res, lower bound of RATIO) from CALIBRATION_POINTS on the calibration bed."""
    sets, bounds = CALIBRATION_POINTS[0], CALIBRATION_POINTS[1]
    r_set = bed_frequency(bed_scene(sets[1], sets[2]), sets[3]) / sets[1]
    r_real = bed_frequency(bed_scene(sets[1], sets[2]), 1.0) / sets[1]
    a_res = sets[4] / (r_set**-2 - r_real**-2)
    r_low = bed_frequency(bed_scene(bounds[1], bounds[2]), bounds[3]) / bounds[1]
    return r_set, a_res, r_low


def _calibration_scene(frequency: float, gamma: float, count: int = CALIBRATION_BED["count"],
                       diameter: float = CALIBRATION_BED["diameter"],
                       inner_radius: float = CALIBRATION_BED["inner_radius"]) -> Scene:
    steel, pmma = BUILTIN_MATERIALS["steel_304"], BUILTIN_MATERIALS["pmma"]
    g = 9.79
    return Scene(diameter=diameter,
                 particle=Elastic(steel.density, steel.youngs_modulus, steel.poisson_ratio),
                 wall=Elastic(pmma.density, pmma.youngs_modulus, pmma.poisson_ratio),
                 count=count, inner_radius=inner_radius,
                 frequency=frequency, amplitude=gamma * g / (2 * math.pi * frequency) ** 2, gravity=g,
                 restitution=0.92)


RATIO, RESONANCE_AMPLITUDE, RATIO_LOWER = _ratio_and_amplitude(_calibration_scene)
# the deepest bed a softened rung was measured within the target on
DEPTH_LIMIT = bed_layers(**CALIBRATION_BED)


def softening_refused(scene: Scene) -> str:
    """Why the scene's bed gets no softened rung ("" when it may): deeper than :data:`DEPTH_LIMIT`."""
    n = bed_layers(scene.count, scene.diameter, scene.inner_radius)
    if n <= DEPTH_LIMIT:
        return ""
    state, f, gamma, s, _, err, _ = PAPER_BED_POINTS[1]
    return (f"the bed's {n} layers are deeper than the {DEPTH_LIMIT} of the bed the softening error was "
            f"calibrated on; on the paper's {bed_layers(**PAPER_BED)}-layer bed stiffness {s:g}, which the "
            f"resonance bound allows, measured {100 * err:.3g} % at state {state}'s drive")


def resonance_error(scene: Scene, stiffness_scale: float) -> tuple[float, float, float]:
    """(f_bed Hz, f_bed / f, predicted softening error: inf below RATIO, 0 at real stiffness)."""
    f_bed = bed_frequency(scene, stiffness_scale)
    ratio = f_bed / scene.frequency
    if stiffness_scale >= 1.0:
        return f_bed, ratio, 0.0
    if not ratio >= RATIO or softening_refused(scene):
        return f_bed, ratio, float("inf")
    real = bed_frequency(scene, 1.0) / scene.frequency
    return f_bed, ratio, RESONANCE_AMPLITUDE * max(ratio**-2 - real**-2, 0.0)


def nearest_preset(stiffness_scale: float, fraction: float) -> str:
    """The preset closest in |ln s - ln s_p| + |ln fraction - ln fraction_p|."""
    return min(FIDELITY_PRESETS, key=lambda p: abs(math.log(stiffness_scale / FIDELITY_PRESETS[p]["stiffness_scale"]))
               + abs(math.log(fraction / FIDELITY_PRESETS[p]["time_step_fraction"])))


def _sound_ok(scene: Scene, preset: str, dt: float, stiffness_scale: float) -> tuple[bool, str]:
    if not scene.acoustic:
        return True, ""
    knobs = {**ACOUSTIC_PRESETS[preset], **scene.acoustic_given}
    step = dt * stiffness_scale**0.4  # real contact time of one DEM step (sample_plan)
    limit, what = 0.5 / scene.f_max, f"acoustic.f_max = {scene.f_max:g} Hz"
    if knobs["method"] == "field":
        cfl = SOUND_CFL * knobs["grid_spacing"] / SOUND_SPEED_AIR
        if cfl < limit:
            limit, what = cfl, f"the k-Wave Courant bound at {1e3 * knobs['grid_spacing']:g} mm"
    if step > limit:
        return False, f"a DEM step of {step:.3g} s of contact time does not resolve {what}"
    return True, ""


def predict(scene: Scene, stiffness_scale: float, fraction: float) -> Prediction:
    """The predicted input-power error and cost of one (stiffness_scale, time_step_fraction)."""
    p = scene.particle
    t_r = rayleigh_time(0.5 * scene.diameter, p, stiffness_scale)
    dt = fraction * t_r
    v = impact_speed(scene)
    t_c = hertz_contact_time(0.5 * scene.diameter, p.density, p.youngs_modulus * stiffness_scale,
                             p.poisson_ratio, speed=v) if v > 0 else math.inf
    steps = t_c / dt
    rest = restitution_error(steps, scene.restitution) if math.isfinite(steps) else TABLE_RESOLUTION
    f_bed, ratio, res = resonance_error(scene, stiffness_scale)
    standard = FIDELITY_PRESETS["standard"]
    cost = (standard["time_step_fraction"] * rayleigh_time(0.5 * scene.diameter, p, standard["stiffness_scale"])) / dt
    preset = nearest_preset(stiffness_scale, fraction)
    sound_ok, why = _sound_ok(scene, preset, dt, stiffness_scale)
    if math.isinf(res):
        why = softening_refused(scene) or f"contact resonance {f_bed:.4g} Hz = {ratio:.3g} f is below {RATIO:.3g} f"
    elif math.isinf(rest):
        why = f"{steps:.3g} steps per contact: fewer than any measured"
    return Prediction(stiffness_scale, fraction, dt, f_bed, ratio, v, steps, rest, res, rest + res, cost, preset,
                      sound_ok, why)


def choose(scene: Scene, target: float = DEFAULT_TARGET, scales=SCALES, fractions=FRACTIONS,
           time_step: float | None = None) -> Choice:
    """The rung with the longest step whose predicted error is ≤ target (ties: the stiffer);
    with none, the one with the smallest predicted error. ``scales`` / ``fractions`` /
    ``time_step`` restrict the ladder to what the case gives explicitly."""
    rungs = []
    for s in scales:
        fr = fractions if time_step is None else [time_step / rayleigh_time(0.5 * scene.diameter, scene.particle, s)]
        rungs += [predict(scene, s, f) for f in fr if 0 < f <= 1.0]
    admissible = [r for r in rungs if r.sound_ok and not r.why_not]
    good = [r for r in admissible if r.error <= target]
    if good:
        best = max(good, key=lambda r: (r.time_step, r.stiffness_scale))
    else:
        best = min(admissible or rungs, key=lambda r: (r.error, -r.time_step))
    return Choice(target, best, bool(good), tuple(rungs), softening_refused(scene))


def scene_of(case, acoustic_given=None) -> Scene:
    """The Scene of a resolved case (any fidelity: the model reads no DEM knob)."""
    pm, wm = case.particle_material, case.wall_material
    return Scene(diameter=case.particles.diameter, particle=Elastic(pm.density, pm.youngs_modulus, pm.poisson_ratio),
                 wall=Elastic(wm.density, wm.youngs_modulus, wm.poisson_ratio), count=case.particles.count,
                 inner_radius=case.container.inner_radius, frequency=case.drive.frequency,
                 amplitude=case.drive.amplitude, gravity=case.dem.gravity, restitution=case.particle_particle.restitution,
                 acoustic="acoustic" in case.physics, f_max=case.acoustic.f_max,
                 acoustic_given=dict(acoustic_given or {}))


def calibration() -> list[dict]:
    """The measured points with the model's f_bed / f and prediction for each (docs/fidelity_auto.md)."""
    out = []
    for state, f, gamma, s, measured, role in CALIBRATION_POINTS:
        scene = _calibration_scene(f, gamma)
        _, ratio, res = resonance_error(scene, s)
        out.append({"state": state, "bed": "calibration", "frequency": f, "gamma": gamma, "stiffness_scale": s,
                    "measured": measured, "ratio": ratio, "predicted": res, "role": role})
    for state, f, gamma, s, fraction, measured, role in PAPER_BED_POINTS:
        scene = _calibration_scene(f, gamma, **PAPER_BED)
        _, ratio, res = resonance_error(scene, s)
        out.append({"state": state, "bed": "paper", "frequency": f, "gamma": gamma, "stiffness_scale": s,
                    "time_step_fraction": fraction, "measured": measured, "ratio": ratio, "predicted": res,
                    "allowed_by_ratio": bool(ratio >= RATIO), "role": role})
    return out
