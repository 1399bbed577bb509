"""The LIGGGHTS 3.8 side of bench/dem_throughput.py: a graindamp scene written as LIGGGHTS input.

A scene is a graindamp ``dem.model.Model`` and the particle positions. This module writes

- the data file (``atom_style granular``: id, type, diameter, density, x, y, z; type 1 is the
  particles, type 2 the container wall material);
- the container as a closed ASCII STL mesh (cylinder of ~0.3 mm facets straddling the inner
  radius, bottom and, with a lid, the lid; outward normals), shaken as one rigid body by
  ``fix move/mesh ... wiggle`` (LIGGGHTS moves meshes, not primitive walls),
  z_c(t) = A sin(ωt) from t = 0 as in graindamp's ``Drive``;
- the input deck, with every material number taken from the Model (``material_numbers``).

The material mapping. Both codes use Hertz–Mindlin with the EDEM damping law
c = -2 sqrt(5/6) β sqrt(S m*) and the same E*, G* mixing rules. LIGGGHTS derives β from the
restitution it is given by β = ln e / sqrt(ln² e + π²); graindamp's β may be calibrated (so that
the realised restitution of the Hertz law is the requested one), so LIGGGHTS is given the e'
whose EDEM β equals the Model's: e' = exp(π β / sqrt(1 - β²)). ``limitForce on`` clips the
total normal force at zero, as graindamp does. Rolling friction: LIGGGHTS's ``cdt`` (constant
directional torque) is the closest to graindamp's EDEM type A; it differs in using the relative
spin of the two bodies, the reduced radius and the elastic normal force only, where graindamp
opposes each body's own spin with μ_r (F_ne + F_nd) r_i. The softened stiffness of a fidelity
preset enters as E·stiffness_scale for both materials (E* and G* scale with it).

``run`` starts ``liggghts`` on one thread and reads the log: the loop time of every ``run``
command and its thermo rows (kinetic energies, particle–particle contacts).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
import re
import shutil
import subprocess

import numpy as np

PARTICLE, WALL = 1, 2  # atom types
# width of a cylinder facet. A facet's middle lies R (1 - cos(π/n)) inside its vertices, 0.34 µm
# at R = 36 mm and n = 720 facets of 0.31 mm; the vertices sit half of that outside R, so the wall
# straddles R. With 180 facets and the vertices on R, the 5.5 µm sag (nine times the 0.6 µm
# overlap of the settled bed's bottom balls) pushed the balls settled against graindamp's exact
# cylinder inwards and broke up the dense bed (0.24 contacts per particle against graindamp's 2.16).
FACET = 2.0 * math.pi * 0.036 / 720
SEGMENTS = 720  # at the paper's cup


def segments_for(radius: float) -> int:
    """Facets of a cylinder of this radius: 16 times an odd number (see ``_cap``), about FACET wide."""
    k = max(1, int(round(2.0 * math.pi * radius / FACET / 16.0)))
    return 16 * (k if k % 2 else k + 1)


def executable() -> str | None:
    """Path of ``liggghts`` on PATH, or None."""
    return shutil.which("liggghts")


# ------------------------------------------------------------------ materials
def restitution_for(beta: float) -> float:
    """The restitution whose EDEM damping ratio LIGGGHTS derives as ``beta`` (β <= 0)."""
    return math.exp(math.pi * beta / math.sqrt(1.0 - beta * beta))


def material_numbers(model) -> dict:
    """Per-type and per-type-pair LIGGGHTS properties of the Model (type 1 particle, 2 wall)."""
    s = model.stiffness_scale
    e_pp, e_pw = restitution_for(model.pp.beta), restitution_for(model.pw.beta)
    # wall–wall entries never act; LIGGGHTS still wants them in range
    pair = lambda pp, pw, ww: [[pp, pw], [pw, ww]]
    return {
        "youngsModulus": [model.particle.youngs_modulus * s, model.wall.youngs_modulus * s],
        "poissonsRatio": [model.particle.poisson_ratio, model.wall.poisson_ratio],
        "coefficientRestitution": pair(e_pp, e_pw, e_pp),
        "coefficientFriction": pair(model.pp.mu_s, model.pw.mu_s, model.pp.mu_s),
        "coefficientRollingFriction": pair(model.pp.mu_r, model.pw.mu_r, model.pp.mu_r),
    }


def _num(v: float) -> str:
    return repr(float(v))


def _property_lines(model) -> list[str]:
    lines = []
    for k, name in enumerate(material_numbers(model).items()):
        key, val = name
        if isinstance(val[0], list):
            flat = " ".join(_num(v) for row in val for v in row)
            lines.append(f"fix m{k} all property/global {key} peratomtypepair 2 {flat}")
        else:
            lines.append(f"fix m{k} all property/global {key} peratomtype {' '.join(_num(v) for v in val)}")
    return lines


# ------------------------------------------------------------------ geometry
def cup_triangles(container, segments: int | None = None) -> np.ndarray:
    """(T, 3, 3) triangles of the container's inner surface, counter-clockwise seen from outside.

    Bottom at z = 0, lid (if any) at z = inner_height; the cylinder's facets straddle the inner
    radius (vertices outside it, facet middles inside it, by the same distance). The caps share
    the cylinder's rim vertices and coarsen inwards (``_cap``).
    """
    segments = segments or segments_for(container.inner_radius)
    r, h = ring_radius(container.inner_radius, segments), container.inner_height
    th = 2.0 * np.pi * np.arange(segments) / segments
    ring = np.stack([r * np.cos(th), r * np.sin(th)], axis=1)
    nxt = np.roll(np.arange(segments), -1)
    lo = np.column_stack([ring, np.zeros(segments)])
    hi = np.column_stack([ring, np.full(segments, h)])
    cap = _cap(ring, r)
    tris = [np.concatenate([cap[:, ::-1], np.zeros(cap.shape[:2] + (1,))], axis=2),  # bottom, -z
            np.stack([lo, lo[nxt], hi[nxt]], axis=1),  # side, normal outward
            np.stack([lo, hi[nxt], hi], axis=1)]
    if container.lid:
        tris.append(np.concatenate([cap, np.full(cap.shape[:2] + (1,), h)], axis=2))  # lid, +z
    return np.concatenate(tris)


def _cap(ring: np.ndarray, r: float) -> np.ndarray:
    """(T, 3, 2) triangles of the disc inside ``ring`` (n points at radius r), counter-clockwise
    seen from +z. Rings of half as many points, each one outer edge length further in, until the
    count is odd, then a fan: a fan from the rim's 720 points would give 720 slivers meeting at the
    axis, whose bounding boxes every ball on the floor falls into (LIGGGHTS bins mesh
    triangles by bounding box), where this gives near-isosceles triangles of 0.3 to 5 mm at the
    rim and 45 fan triangles."""
    out, outer, n = [], ring, len(ring)
    while n % 2 == 0 and n >= 12:  # below 12 points a ring one edge further in has no room
        r = r * (1.0 - 2.0 * np.pi / n)
        m = n // 2
        th = 2.0 * np.pi * np.arange(m) / m
        inner = np.stack([r * np.cos(th), r * np.sin(th)], axis=1)
        j = np.arange(m)
        o0, o1, o2 = outer[2 * j], outer[2 * j + 1], outer[(2 * j + 2) % n]
        i0, i1 = inner[j], inner[(j + 1) % m]
        out += [np.stack(t, axis=1) for t in ((o0, o1, i0), (o1, o2, i1), (o1, i1, i0))]
        outer, n = inner, m
    c = np.zeros((n, 2))
    out.append(np.stack([c, outer, np.roll(outer, -1, axis=0)], axis=1))
    return np.concatenate(out)


def ring_radius(radius: float, segments: int) -> float:
    """Vertex radius whose facets straddle ``radius``: the middle of a facet as far inside it as
    a vertex is outside."""
    return radius / (0.5 * (1.0 + math.cos(math.pi / segments)))


def write_stl(path, tris: np.ndarray, name: str = "cup"):
    """ASCII STL of (T, 3, 3) triangles, facet normals from the vertex order."""
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    out = [f"solid {name}"]
    for t, nn in zip(tris, n):
        out.append(f"  facet normal {nn[0]:.17g} {nn[1]:.17g} {nn[2]:.17g}")
        out.append("    outer loop")
        out += [f"      vertex {v[0]:.17g} {v[1]:.17g} {v[2]:.17g}" for v in t]
        out += ["    endloop", "  endfacet"]
    out.append(f"endsolid {name}")
    Path(path).write_text("\n".join(out) + "\n")


def read_stl(path) -> np.ndarray:
    """(T, 3, 3) triangles of an ASCII STL file."""
    v = [list(map(float, ln.split()[1:4])) for ln in Path(path).read_text().splitlines()
         if ln.strip().startswith("vertex")]
    return np.array(v).reshape(-1, 3, 3)


def box(model, margin: float | None = None) -> tuple[float, ...]:
    """Simulation box (xlo, xhi, ylo, yhi, zlo, zhi) holding the container over its whole stroke."""
    c = model.container
    m = margin if margin is not None else 4.0 * float(model.radius.max())
    a = abs(model.drive.amplitude)
    return (-c.inner_radius - m, c.inner_radius + m, -c.inner_radius - m, c.inner_radius + m,
            -a - m, c.inner_height + a + m)


# ------------------------------------------------------------------ data file
def write_data(path, positions, model):
    """The particles as a LIGGGHTS data file (atom_style granular), numbers written exactly."""
    x = np.asarray(positions, float).reshape(-1, 3)
    b = box(model)
    lines = ["LIGGGHTS data file written by bench/_liggghts.py", "",
             f"{x.shape[0]} atoms", "2 atom types", "",
             f"{_num(b[0])} {_num(b[1])} xlo xhi", f"{_num(b[2])} {_num(b[3])} ylo yhi",
             f"{_num(b[4])} {_num(b[5])} zlo zhi", "", "Atoms", ""]
    d = 2.0 * model.radius
    rho = model.particle.density
    for k in range(x.shape[0]):
        lines.append(f"{k + 1} {PARTICLE} {_num(d[k])} {_num(rho)} {_num(x[k, 0])} {_num(x[k, 1])} {_num(x[k, 2])}")
    Path(path).write_text("\n".join(lines) + "\n")


def read_data(path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions (N, 3), radii (N,) and densities (N,) of a data file, in atom-id order."""
    text = Path(path).read_text().splitlines()
    start = text.index("Atoms") + 2
    rows = np.array([list(map(float, ln.split())) for ln in text[start:] if ln.strip()])
    rows = rows[np.argsort(rows[:, 0])]
    return rows[:, 4:7], 0.5 * rows[:, 2], rows[:, 3]


# ------------------------------------------------------------------ deck
def deck(model, data_file, mesh_file, runs: list[int], thermo_every: int, extra: str = "") -> str:
    """Input deck: the scene, then one ``run`` per entry of ``runs`` (each read apart in the log)."""
    d = model.drive
    lines = [
        "atom_style granular", "atom_modify map array", "boundary f f f", "newton off",
        "communicate single vel yes", "units si", "processors 1 1 1",
        "hard_particles yes",  # LIGGGHTS refuses E > 1e9 Pa in SI units without it
        f"read_data {data_file}",
        f"neighbor {_num(model.skin)} bin", "neigh_modify delay 0",
        *_property_lines(model),
        "pair_style gran model hertz tangential history rolling_friction cdt limitForce on",
        "pair_coeff * *",
        f"timestep {_num(model.time_step)}",
        f"fix cup all mesh/surface file {mesh_file} type {WALL}",
        # the wall fix takes the normal model's keywords after the geometry
        "fix walls all wall/gran model hertz tangential history rolling_friction cdt "
        "mesh n_meshes 1 meshes cup limitForce on",
    ]
    if d.frequency > 0.0 and d.amplitude != 0.0:
        lines.append(f"fix shake all move/mesh mesh cup wiggle amplitude 0. 0. {_num(d.amplitude)} "
                     f"period {_num(1.0 / d.frequency)}")
    if model.gravity:
        lines.append(f"fix grav all gravity {_num(model.gravity)} vector 0. 0. -1.")
    lines += [
        "fix integr all nve/sphere",
        "compute rke all erotate/sphere",
        "compute cpa all contact/atom",
        "compute ncont all reduce sum c_cpa",
        extra,
        f"thermo_style custom {' '.join(THERMO)}",
        "thermo_modify norm no",
        f"thermo {int(thermo_every)}",
    ]
    lines += [f"run {int(n)}" for n in runs]
    return "\n".join(ln for ln in lines if ln) + "\n"


def parse_numbers(deck_text: str) -> dict:
    """The material numbers a deck gives LIGGGHTS, read back as ``material_numbers`` returns them."""
    out = {}
    for ln in deck_text.splitlines():
        w = ln.split()
        if len(w) > 4 and w[3] == "property/global":
            vals = [float(v) for v in w[7 if w[5] == "peratomtypepair" else 6:]]
            out[w[4]] = [vals[0:2], vals[2:4]] if w[5] == "peratomtypepair" else vals
    return out


# ------------------------------------------------------------------ running and reading
# what the deck's thermo rows hold, in order: kinetic energies (J), sum of contacts per atom
THERMO = ("step", "atoms", "ke", "c_rke", "c_ncont")
LOOP = re.compile(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms")


def parse_log(text: str) -> list[dict]:
    """One dict per ``run``: loop time (s), steps, atoms, and its thermo rows (lower-case name,
    without c_ or v_, -> array; the row of the run's first step included)."""
    runs, header, rows = [], None, []
    for ln in text.splitlines():
        w = ln.split()
        if w and w[0] == "Step":
            header, rows = [h.lower().removeprefix("c_").removeprefix("v_") for h in w], []
            continue
        m = LOOP.search(ln)
        if m:
            cols = {h: np.array([r[k] for r in rows]) for k, h in enumerate(header or [])}
            runs.append({"loop": float(m[1]), "procs": int(m[2]), "steps": int(m[3]),
                         "atoms": int(m[4]), "thermo": cols})
            header = None
            continue
        if header and len(w) == len(header):
            try:
                rows.append([float(v) for v in w])
            except ValueError:
                pass
    return runs


def run(model, positions, workdir, runs: list[int], thermo_every: int, extra: str = "",
        timeout: float | None = None, segments: int | None = None) -> list[dict]:
    """Write the scene into workdir, run LIGGGHTS on one thread, return ``parse_log`` of its log."""
    exe = executable()
    if exe is None:
        raise FileNotFoundError("liggghts is not on PATH")
    w = Path(workdir)
    w.mkdir(parents=True, exist_ok=True)
    write_data(w / "bed.data", positions, model)
    write_stl(w / "cup.stl", cup_triangles(model.container, segments))
    (w / "in.scene").write_text(deck(model, "bed.data", "cup.stl", runs, thermo_every, extra))
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    # "-screen none" crashes 3.8's STL reader (it prints to the missing screen): use a file
    p = subprocess.run([exe, "-in", "in.scene", "-log", "log.scene", "-echo", "none", "-screen", "screen.txt",
                        "-nocite"], cwd=w, env=env, capture_output=True, text=True, timeout=timeout)
    log = (w / "log.scene").read_text(errors="replace") if (w / "log.scene").exists() else ""
    if p.returncode != 0 or "ERROR" in log:
        err = [ln for ln in (log + p.stdout + p.stderr).splitlines() if "ERROR" in ln]
        raise RuntimeError(f"liggghts failed (exit {p.returncode}): {err[-1] if err else log[-500:]}")
    return parse_log(log)
