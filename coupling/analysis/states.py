"""Vibration states (docs/physics.md §8): measures of a run's motion and the classifier.

The paper names five states (solid-like, micro-vibration, intermediate, strong, gas-like)
from kinetic-energy profiles at t = 0.5 T and high-speed video. graindamp labels a run from
measures that do not depend on the contact stiffness or the time step: each is set by the
bed's ballistics or its geometry, not by how long a contact lasts or how far it overlaps.

- ``flight_fraction``: the fraction of the window in which the bed's centre of mass falls
  freely, a_cm < -(1 - FLIGHT_FORCE) g, i.e. the walls carry less than FLIGHT_FORCE of the
  bed's weight. From the record-interval mean wall force on the bed, which is M (a_cm + g)
  exactly (every wall: bottom, side friction, lid). How long the bed flies is set by the
  drive (a completely inelastic bed takes off when the container's acceleration falls below
  -g and lands on a ballistic arc: :func:`inelastic_bed_flight`), not by the impact's
  duration, which is short against a record interval at every fidelity (a few µs).
- ``lift``: the peak-to-peak excursion of the centre of mass relative to the container bottom
  in a drive period (the median over the window's periods: a bed still settling drifts), in
  diameters, and ``lift_over_amplitude`` the same over the container's amplitude A. For a
  bouncing bed both are ballistic: lift / A depends on Γ alone, and lift / d = (lift / A) S / Γ
  falls as 1 / f² at fixed Γ; a bed riding with the cup moves in it only by its contacts'
  compression, a small fraction of A where the fidelity keeps the bed's contact resonance
  well above f.
- ``enduring_coordination``: particle–particle pairs per particle whose surfaces are within
  GAP_TOLERANCE d of touching in two consecutive frames (frames.nc, one drive period, about
  T / 50 apart): contacts that last, not collisions. Overlaps are under 0.01 d at every
  allowed stiffness (0.002 d for a 0.2 m/s impact at 1 % of the real stiffness), far inside
  the tolerance, so softening does not change the count; a binary collision lasts µs and its
  pair is apart again one frame later. ``geometric_coordination`` is the same count at one
  instant, and ``coordination`` the contact count at an instant (stiffness-dependent: a
  softer contact lasts longer, so more collisions are caught in progress; kept for reference).
- ``enduring_ratio``: the same lasting pairs, counted for the particles of the top TOP_LAYERS
  layers (``top_enduring_coordination``: the highest particles, as many as two hexagonal
  monolayers on the floor hold, :func:`top_count`), over that count in the bed the run started
  from (``rest_coordination``: its settled or packing-file positions, :func:`rest_coordination`).
  Z_e grows with depth (a bulk particle has neighbours above and below: 3.2-3.3 pairs per
  particle in a two-layer bed at rest, 5.9-7.1 in the paper's 17-layer one); the ratio does not:
  it is 1 for a bed at rest of any depth, and the top two layers are where a bed fluidises.
- ``packing_half_period`` and ``ke_top_ratio``: the paper's Fig. 2 measure, from the profiles
  at phase 0.5 (dem.nc ``particles_per_bin``, ``ke_profile_translational``): the
  particle-weighted mean packing fraction of the one-diameter height bins, and the kinetic
  energy per particle of the top bins holding a tenth of the bed over that of the whole bed.
- ``shaking_strength`` S = (A ω)² / (g d): twice the height, in diameters, that a ball leaving
  the floor at the container's peak speed rises. Γ says whether the bed can leave the floor;
  S says how far its particles can fly once it does.
- ``period_multiple``: the response period in drive periods (energy.nc
  ``response_period_multiple``, coupling.analysis.vibration): 2 for a period-doubled bed.
- ``temperature_ratio``: T_g / (A ω)², T_g = <|v - <v>|²>/3 (stiffness-dependent: it
  counts the contact-vibration speeds of a loaded bed; kept for reference).

``classify`` uses lift_over_amplitude, flight_fraction, lift and enduring_ratio; S, the
Fig. 2 profile and the period multiple are reported beside them. The thresholds, the runs
that set them and the runs that checked them are below and in docs/vibration_states.md.
"""

from __future__ import annotations

import math

import numpy as np

FLIGHT_FORCE = 0.1  # walls carrying under 10 % of the bed's weight: the centre of mass falls freely
GAP_TOLERANCE = 0.02  # surfaces within 2 % of a diameter: touching, at every allowed stiffness
TOP_SHARE = 0.1  # the top bins holding a tenth of the bed: "the particles in the upper layer"
TOP_LAYERS = 2  # the lasting contacts of the top two layers: the depth of the calibration beds


def shaking_strength(amplitude: float, omega: float, gravity: float, diameter: float) -> float:
    """S = (A ω)² / (g d) (Pak & Behringer 1993; Eshuis et al. 2005, 2007)."""
    return (amplitude * omega) ** 2 / (gravity * diameter) if gravity > 0 else float("nan")


def flight_fraction(force_on_bed, bed_weight: float, threshold: float = FLIGHT_FORCE) -> float:
    """Fraction of record intervals whose mean wall force on the bed (N, z, every wall) is
    below ``threshold`` × the bed's weight: the centre of mass falls at a_cm < -(1 - threshold) g."""
    f = np.asarray(force_on_bed, float)
    f = f[np.isfinite(f)]
    return float(np.mean(f < threshold * bed_weight)) if f.size and bed_weight > 0 else float("nan")


def _touching(xk, r, tolerance):
    """Pairs (i < j) of frame ``xk`` whose surface gap is under ``tolerance`` × their mean diameter."""
    from scipy.spatial import cKDTree

    p = cKDTree(xk).query_pairs(2.0 * r.max() * (1.0 + tolerance), output_type="ndarray")
    if p.size == 0:
        return set()
    keep = np.linalg.norm(xk[p[:, 0]] - xk[p[:, 1]], axis=1) < (r[p[:, 0]] + r[p[:, 1]]) * (1.0 + tolerance)
    return set(map(tuple, p[keep]))


def frame_pairs(x, radius, tolerance: float = GAP_TOLERANCE) -> list[set]:
    """The touching pairs of each frame of x (frame, particle, 3), m (:func:`_touching`): what
    :func:`enduring_coordination` and :func:`top_coordination` count, found once for both."""
    x = np.asarray(x, float)
    r = np.broadcast_to(np.asarray(radius, float), x.shape[1:2])
    return [_touching(xk, r, tolerance) for xk in x]


def enduring_coordination(x, radius, tolerance: float = GAP_TOLERANCE, *, sets=None) -> tuple[float, float]:
    """(enduring, instantaneous) particle–particle pairs per particle from frames x (frame,
    particle, 3), m: a pair counts when its surface gap is under ``tolerance`` × its mean
    diameter; enduring pairs count in two consecutive frames, averaged over the frame pairs.
    ``sets``: the frames' :func:`frame_pairs`, where the caller has them."""
    x = np.asarray(x, float)
    n = x.shape[1] if x.ndim == 3 else 0
    if x.shape[0] < 1 or n < 2:
        return float("nan"), float("nan")
    sets = frame_pairs(x, radius, tolerance) if sets is None else sets
    inst = float(np.mean([2.0 * len(s) / n for s in sets]))
    if len(sets) < 2:
        return float("nan"), inst
    lasting = [2.0 * len(a & b) / n for a, b in zip(sets[:-1], sets[1:])]
    return float(np.mean(lasting)), inst


def top_count(count: int, floor_area: float, radius: float, layers: float = TOP_LAYERS) -> int:
    """How many balls make the top ``layers`` layers of a bed on a floor of ``floor_area`` (m²):
    a layer is a hexagonal monolayer of balls of ``radius``, floor_area / (2 √3 r²) balls (area
    fraction π / (2 √3)), at most the whole bed. Two such layers hold 2351 balls of 2 mm in
    the paper's Φ72 mm cup: every ball of the 2000-ball calibration beds."""
    per_layer = floor_area / (2.0 * math.sqrt(3.0) * radius ** 2)
    return int(min(count, max(1, round(layers * per_layer))))


def top_coordination(x, radius, top: int, tolerance: float = GAP_TOLERANCE, *, sets=None) -> float:
    """Lasting pairs per particle of the ``top`` highest particles of frames x (frame,
    particle, 3), m: for each of them, its partners (anywhere in the bed) within ``tolerance`` of
    touching in two consecutive frames, the top ranked by height in the earlier frame; averaged
    over the frame pairs. From one frame (a bed at rest: every frame the same), its pairs in it.
    ``sets``: the frames' :func:`frame_pairs`, where the caller has them."""
    x = np.asarray(x, float)
    n = x.shape[1] if x.ndim == 3 else 0
    if x.shape[0] < 1 or n < 2 or top < 1:
        return float("nan")
    sets = frame_pairs(x, radius, tolerance) if sets is None else sets
    pairs = [(a, a) for a in sets] if len(sets) == 1 else list(zip(sets[:-1], sets[1:]))
    out = []
    for k, (a, b) in enumerate(pairs):
        both = np.fromiter((i for pair in a & b for i in pair), dtype=np.int64)  # bincount needs no order
        partners = np.bincount(both, minlength=n)
        highest = np.argsort(x[k, :, 2], kind="stable")[::-1][:top]
        out.append(partners[highest].mean())
    return float(np.mean(out))


def rest_coordination(positions, radius, floor_area: float) -> float:
    """:func:`top_coordination` of the top TOP_LAYERS layers of a bed at rest (``positions``:
    (particle, 3), m): the reference the lasting contacts of the driven bed are taken over."""
    x = np.asarray(positions, float)
    r = np.broadcast_to(np.asarray(radius, float), x.shape[:1])
    return top_coordination(x[None], r, top_count(r.size, floor_area, float(r.mean())))


def half_period_profile(count, ke, *, diameter: float, floor_area: float, top_share: float = TOP_SHARE):
    """(packing, ke_top_ratio) from one phase's profiles: ``count`` particles and ``ke`` (J)
    per height bin one diameter tall over a floor of ``floor_area`` (m²). Packing: the
    particle-weighted mean of the bins' packing fractions n (π d³/6) / (floor_area d);
    ke_top_ratio: energy per particle of the top bins holding ``top_share`` of the particles
    (the last one in part) over that of the bed."""
    n = np.nan_to_num(np.asarray(count, float))
    e = np.nan_to_num(np.asarray(ke, float))
    total = n.sum()
    if total <= 0:
        return float("nan"), float("nan")
    phi = n * (math.pi * diameter ** 3 / 6.0) / (floor_area * diameter)
    packing = float((n * phi).sum() / total)
    want, got_n, got_e = top_share * total, 0.0, 0.0
    for k in range(n.size - 1, -1, -1):
        if n[k] <= 0:
            continue
        take = min(1.0, (want - got_n) / n[k])
        got_n += take * n[k]
        got_e += take * e[k]
        if got_n >= want * (1 - 1e-12):
            break
    return packing, float((got_e / got_n) / (e.sum() / total)) if e.sum() > 0 else float("nan")


def inelastic_bed_flight(gamma: float, periods: int = 60, settle: int = 20) -> float:
    """Flight fraction of a completely inelastic ball on a plate z = A sin ωt (the bouncing-bed
    model: Mehta & Luck 1990; Melby et al. 2005): it leaves the plate when the plate's
    acceleration falls below -g and, on landing, takes the plate's velocity, staying on it
    while the plate's acceleration is above -g. Mean over ``periods`` periods after ``settle``."""
    if gamma <= 1.0:
        return 0.0
    from scipy.optimize import brentq
    # units: time ωt, length g / ω²: plate Γ sin θ, gravity 1
    zp = lambda th: gamma * math.sin(th)
    vp = lambda th: gamma * math.cos(th)
    takeoff = math.asin(1.0 / gamma)  # Γ sin θ = 1 with the plate's acceleration falling
    th, flying, end, step = takeoff, 0.0, 2 * math.pi * (settle + periods), 1e-3
    start_count = 2 * math.pi * settle
    while th < end:
        z0, v0 = zp(th), vp(th)
        gap = lambda t: z0 + v0 * (t - th) - 0.5 * (t - th) ** 2 - zp(t)
        t = th + step
        while gap(t) > 0.0:
            t += step
        land = brentq(gap, t - step, t) if t - step > th else t
        lo, hi = max(th, start_count), min(land, end)
        flying += max(0.0, hi - lo)
        if gamma * math.sin(land) > 1.0:
            th = land  # the plate falls faster than g: the ball leaves it at once
            continue
        # on the plate until its acceleration falls below -g again
        th = takeoff + 2 * math.pi * math.ceil((land - takeoff) / (2 * math.pi))
    return flying / (end - start_count)


def period_excursion(z, t, frequency: float) -> float:
    """Median over whole drive periods of the peak-to-peak of ``z`` (m) sampled at times ``t``
    (s): the bed's excursion each period, without the slow drift of a bed still settling."""
    z, t = np.asarray(z, float), np.asarray(t, float)
    if z.size < 2:
        return float("nan")
    k = np.floor((t - t[0]) * frequency * (1 + 1e-9)).astype(int) if frequency > 0 else np.zeros(z.size, int)
    # a sample on a period boundary closes the period before it as well as opening the next
    p2p = [np.ptp(np.concatenate([z[k == j], z[k == j + 1][:1]])) for j in range(k.max()) if np.any(k == j)]
    return float(np.median(p2p)) if p2p else float(np.ptp(z))


def state_metrics(dem, energy, case, frames=None, rest_coordination: float | None = None) -> dict:
    """The measures of one run from dem.nc, energy.nc and (for the coordination of lasting
    contacts) frames.nc; without frames those are NaN. ``rest_coordination``: the top layers'
    pairs per particle in the bed the run started from (:func:`rest_coordination`; None or NaN
    where it is not known: then ``enduring_ratio`` is NaN)."""
    d = case.drive
    n = case.particles.count
    bed_mass = case.particles.total_mass
    g = case.dem.gravity
    diameter = case.particles.diameter
    walls = dem.bed_force_mean.values[1:]  # force of the bed on each wall; on the bed: minus that
    flight = flight_fraction(-walls.sum(axis=1), bed_mass * g)
    tg = float(dem.granular_temperature.mean())
    aw = d.amplitude * d.omega
    z_cm = dem.potential_energy.values / (bed_mass * g) if g > 0 else np.zeros(dem.sizes["time"])
    rel = z_cm - dem.container_z.values
    lift = float(period_excursion(rel, dem.time.values, d.frequency) / diameter)
    coord = float(2.0 * dem.contacts.sel(contact="particle_particle").mean() / n)
    if frames is not None and frames.sizes.get("frame", 0) >= 2:
        radius = frames.radius.values if "radius" in frames else diameter / 2
        x = frames.position.values
        sets = frame_pairs(x, radius)  # the pair search is the costly part: once for both counts
        z_e, z_g = enduring_coordination(x, radius, sets=sets)
        top = top_count(n, math.pi * case.container.inner_radius ** 2, float(np.mean(radius)))
        z_top = top_coordination(x, radius, top, sets=sets)
    else:
        z_e = z_g = z_top = float("nan")
    rest = float("nan") if rest_coordination is None else float(rest_coordination)
    ratio = z_top / rest if rest > 0 else float("nan")
    packing = ke_top = float("nan")
    if "particles_per_bin" in dem and dem.sizes.get("phase", 0):
        ph = int(np.argmin(np.abs(dem.phase.values - 0.5)))
        packing, ke_top = half_period_profile(
            dem.particles_per_bin.values[ph], dem.ke_profile_translational.values[ph], diameter=diameter,
            floor_area=math.pi * case.container.inner_radius ** 2)
    multiple = int(energy.response_period_multiple.values) if "response_period_multiple" in energy else 0
    return {"frequency": float(d.frequency), "gamma": float(d.gamma),
            "shaking_strength": shaking_strength(d.amplitude, d.omega, g, diameter),
            "flight_fraction": flight, "lift": lift,
            "lift_over_amplitude": lift * diameter / d.amplitude if d.amplitude > 0 else float("nan"),
            "enduring_coordination": z_e, "top_enduring_coordination": z_top,
            "rest_coordination": rest, "enduring_ratio": ratio,
            "geometric_coordination": z_g, "packing_half_period": packing, "ke_top_ratio": ke_top,
            "period_multiple": multiple,
            "temperature_ratio": tg / aw**2 if aw > 0 else float("nan"), "granular_temperature": tg,
            "coordination": coord}


# Thresholds, with the reason for each (docs/vibration_states.md gives the runs that set each
# round's thresholds and the runs, measured after they were fixed, that checked them).
# Round 1 placed them on the paper's states a-e (2000-ball beds, bench/vibration_states_study.py)
# and split micro-vibration from intermediate by flight fraction (under 0.05): it labelled 3 of
# its 10 check runs against the paper's text, as the bed's flight at Γ 1.2 grows as f falls
# while its contacts last. Round 2 (thresholds placed on round 1's fifteen runs) split them by
# the lasting contacts; of its check runs, 20 Hz Γ 1.2 flew 38 % of the time (as the inelastic
# ball does at that Γ) yet moved in the cup by only 0.14 A, and read solid-like. Round 3 (on
# rounds 1 and 2's runs) also asks a solid-like bed never to leave the floor.
SOLID_FLIGHT = 0.02  # under one record interval in 50 in free fall: it never leaves the floor
# (0 in every run the paper calls solid-like; 0.385 at 20 Hz, Γ 1.2)
SOLID_LIFT = 0.2  # the bed's excursion in the cup under 0.2 A: it rides with the cup (0.064 at most
# where the paper says solid-like, 0.94 at least elsewhere). A loaded bed's own contact
# compression stays under (f / f_bed)² ≈ 0.03 A where the fidelity keeps its contact
# resonance f_bed ≥ 5.86 f (coupling.case.auto_fidelity.RATIO)
STRONG_LIFT = 0.5  # the centre of mass rises half a diameter in the cup each period: the bed
# bounces as a whole (0.24 at most below, 0.60 at least above)
# Round 4 (on the same 29 runs as round 3) moved that last split from Z_e to Z_e over the bed's
# own count at rest, in its top two layers (``enduring_ratio``): a deep bed's bulk keeps its
# contacts whatever its top does (the paper's 17-layer bed had Z_e 7.8-7.9 in states c and e,
# a two-layer bed 0.65-1.17), and the top two layers are the whole of a calibration bed.
MICRO_RATIO = 0.62  # the top layers keep at least 0.62 of their contacts at rest: the particles
# vibrate in place (0.652 at least where the paper says micro-vibration, 0.582 at most where it
# says intermediate, v_300_2.5's 0.735 apart: docs/vibration_states.md)
GAS_RATIO = 0.27  # under about a quarter of them: most fly free between collisions (0.212 at most
# where gas-like, 0.333 at least where intermediate)


STATES = ("solid-like", "micro-vibration", "strong", "gas-like", "intermediate")  # what classify returns


def classify(m: dict) -> str:
    """Label a run from ``state_metrics``: solid-like, micro-vibration, strong, gas-like or intermediate.

    In order: a bed that moves in the cup by less than SOLID_LIFT of the cup's amplitude and
    never leaves its floor (flight fraction under SOLID_FLIGHT) is solid-like; one whose centre
    of mass rises STRONG_LIFT diameters in the cup each period is strong; otherwise by the
    lasting contacts of its top layers over those at rest (``enduring_ratio``): at least
    MICRO_RATIO micro-vibration, under GAS_RATIO gas-like, between them intermediate. Without
    frames or the bed at rest (enduring_ratio NaN) that last split reads intermediate."""
    if not m["lift_over_amplitude"] >= SOLID_LIFT and not m["flight_fraction"] >= SOLID_FLIGHT:
        return "solid-like"
    if m["lift"] >= STRONG_LIFT:
        return "strong"
    ratio = m.get("enduring_ratio", float("nan"))
    if ratio >= MICRO_RATIO:
        return "micro-vibration"
    if ratio < GAS_RATIO:
        return "gas-like"
    return "intermediate"
