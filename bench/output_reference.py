"""docs/outputs.md: every file a run writes and what is in it, read from a real run.

Runs a tiny case with all three physics (60 balls, fast fidelity, 1 transient + 2 analysis
periods, k-Wave windows for the sound, two minutes of heat) into a temporary folder, opens
every file the run wrote and writes docs/outputs.md: for each NetCDF file its dimensions,
coordinates, variables (dimensions, units, long_name, further attributes) and global
attributes; for manifest.json its top-level keys; for the VTU files their points, cells and
data arrays; for the PNG figures their size. Nothing in the tables is typed by hand, so the
reference cannot fall behind the code: rerun this script after changing an output.

    python bench/output_reference.py              # writes docs/outputs.md (about a minute)
    python bench/output_reference.py --out FILE   # somewhere else
    python bench/output_reference.py --keep DIR   # also keep the run's files in DIR
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
from pathlib import Path
import platform
import struct
import sys
import tempfile
import time

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from bench import _provenance  # noqa: E402

import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

DOC = ROOT / "docs" / "outputs.md"

# The smallest all-physics case the validation accepts that still exercises every output:
# tests/coupling/test_full_case.py's settings (test_pipeline.small_case with all physics and
# k-Wave windows), with a shorter heat run.
CASE = {
    "case": {"name": "output_reference", "seed": 3, "physics": ["dem", "thermal", "acoustic"],
             "fidelity": "fast"},
    "particles": {"material": "steel_304", "diameter": 2.0e-3, "count": 60},
    "container": {"material": "pmma", "inner_diameter": 14.0e-3, "inner_height": 12.0e-3,
                  "wall_thickness": 3.0e-3, "lid": True},
    "drive": {"frequency": 100.0, "gamma": 3.0, "transient_periods": 1, "analysis_periods": 2},
    "dem": {"settle_time": 0.1, "time_step_fraction": 0.2},
    "thermal": {"duration": 120.0, "time_step": 30.0},
    "acoustic": {"method": "field", "field_windows": 1, "field_window": 5e-4},
}

# What each file is for, one line each (the tables below it are read from the file).
FILES = {
    "energy.nc": "The energy distribution of the analysis window: input work and power (ledger and "
                 "impedance head), dissipation by mechanism and contact class, stored-energy change, "
                 "spring exchange, closure, loss factor and dynamic mass, sound by band and path, the "
                 "heat books of the heat run, 95 % half-widths (`*_half_width`, named by each variable's "
                 "`ancillary_variables`), the energy distribution `share[form]`, the paper's ratios and "
                 "the steadiness verdict (`steady`, `converged`, `steady_reason`, the periods used), "
                 "the vibration state (`vibration_state`) and its metrics (`state_*`), and the heat "
                 "stage's settings and diagnostics (`heat_*`, the numbers of thermal.nc). Global "
                 "attributes carry texts only: why the shares are NaN (`share_reason`), the heat "
                 "stage's definitions and boundaries.",
    "dem.nc": "Time series of the analysis window at the record rate (container motion, bed force, "
              "energies, cumulative ledger, contacts), kinetic-energy profiles against height at "
              "the chosen phases, and the granular temperature.",
    "acoustic.nc": "Sound radiated outside the container: spectra and band energies and powers per "
                   "path (particles, wall), sound power levels, 1 m and near-field levels, the sound "
                   "generated into the air and where the part that does not reach the room goes "
                   "(docs/physics.md §6.8); with "
                   "`acoustic.method = \"field\"` also the k-Wave calibration ratios and the ISO 3744 "
                   "microphone levels.",
    "thermal.nc": "The heat run: particle, container, probe and IR temperatures over time, the heat "
                  "budget over time, per-particle sources and final temperatures, the container's "
                  "field at its FEM nodes at every time (`container_temperature`) and at the end "
                  "(`container_temperature_final`) on a UGRID mesh (`container_mesh`: the quarters of "
                  "the biquadratic elements, whose nodes are the degrees of freedom, "
                  "`container_face_nodes` their connectivity), the IR maps, self-diffusion, and "
                  "the heat model's settings and diagnostics as scalar variables.",
    "frames.nc": "One drive period of particle frames for the virtual camera (`graindamp report`) "
                 "and ParaView: positions, velocities, spins, energies, and the walls' and the other "
                 "particles' net contact force on each particle.",
    "manifest.json": "The resolved case, versions, seed, status, wall and CPU time per stage, "
                     "fidelity knobs, settling report and DEM statistics.",
    "particles.vtu": "The particles at the last frame of frames.nc, for ParaView (one vertex per "
                     "particle, in the container frame, with its id, radius, velocity, speed, kinetic "
                     "energy, spin, and the walls' and the other particles' contact force; with the heat "
                     "run's final temperature when "
                     "the heat stage ran).",
    "particles.pvd": "Every frame of frames.nc (one drive period) as a ParaView time series: a "
                     "collection of `particles/particles_NNNN.vtu` with the frames' times and the "
                     "point data of particles.vtu but the temperature.",
    "container.vtu": "The container's final temperature field for ParaView: the axisymmetric "
                     "finite-element solution revolved about the axis (same frame as particles.vtu).",
    "container.pvd": "The container's temperature over the heat run as a ParaView time series: a "
                     "collection of `container/container_NNNN.vtu`, thermal.nc's `container_temperature` "
                     "at up to 25 of its times, evenly spread with the first and the last (every 5 min "
                     "of a 2 h run; the collection's time values, s), on container.vtu's mesh with its "
                     "point data; the last is container.vtu. thermal.nc holds every time.",
    "ke_profile.png": "Kinetic energy against height at the recorded phases (paper Fig. 2).",
    "ir_outer_surface.png": "Virtual infrared image of the container's outer side wall at the end "
                            "of the heat run.",
}
ORDER = ["energy.nc", "dem.nc", "acoustic.nc", "thermal.nc", "frames.nc", "manifest.json"]
MAX_VALUE = 100  # characters of an attribute value shown


# ------------------------------------------------------------------------------ rendering
def cell(x) -> str:
    """Text for one Markdown table cell: pipes escaped, newlines folded, empty as '—'."""
    s = " ".join(str(x).split())
    return s.replace("|", "\\|") if s else "—"


def value_text(v) -> str:
    """An attribute value as a short text (arrays as lists, long texts cut)."""
    if isinstance(v, np.ndarray):
        v = v.tolist()
    if isinstance(v, (np.floating, float)):
        s = f"{float(v):.6g}"
    elif isinstance(v, (list, tuple)):
        s = "[" + ", ".join(f"{x:.6g}" if isinstance(x, float) else str(x) for x in v) + "]"
    else:
        s = str(v)
    return s if len(s) <= MAX_VALUE else s[: MAX_VALUE - 1] + "…"


def _dims(var) -> str:
    return ", ".join(var.dims) if var.dims else "(scalar)"


def _more(attrs) -> str:
    return ", ".join(f"`{k}`" for k in attrs if k not in ("units", "long_name"))


def variable_rows(ds: xr.Dataset) -> list[str]:
    """One table row per data variable: name, dimensions, units, long_name, other attributes."""
    rows = []
    for name, var in ds.data_vars.items():
        a = var.attrs
        rows.append(f"| `{name}` | {cell(_dims(var))} | {cell(a.get('units', ''))} | "
                    f"{cell(a.get('long_name', ''))} | {cell(_more(a))} |")
    return rows


def coordinate_rows(ds: xr.Dataset) -> list[str]:
    """One table row per coordinate: name, dimensions, units, long_name, values in this run."""
    rows = []
    for name, var in ds.coords.items():
        a = var.attrs
        vals = var.values
        shown = value_text(vals) if vals.dtype.kind in "OUS" and vals.size <= 12 else f"{vals.size} values"
        rows.append(f"| `{name}` | {cell(_dims(var))} | {cell(a.get('units', ''))} | "
                    f"{cell(a.get('long_name', ''))} | {cell(shown)} |")
    return rows


def attribute_rows(attrs: dict) -> list[str]:
    """One table row per global attribute: name and its value in this run."""
    return [f"| `{k}` | {cell(value_text(v))} |" for k, v in attrs.items()]


def dataset_section(filename: str, ds: xr.Dataset, description: str = "") -> str:
    """The Markdown section of one NetCDF file."""
    out = [f"## {filename}", ""]
    if description:
        out += [description, ""]
    if ds.sizes:
        out += ["Dimensions (size in this run): "
                + ", ".join(f"`{d}` {n}" for d, n in ds.sizes.items()) + ".", ""]
    if ds.coords:
        out += ["| coordinate | dimensions | units | long_name | values in this run |",
                "|---|---|---|---|---|", *coordinate_rows(ds), ""]
    out += ["| variable | dimensions | units | long_name | more attributes |",
            "|---|---|---|---|---|", *variable_rows(ds), ""]
    if ds.attrs:
        out += ["Global attributes (values of this run):", "",
                "| attribute | value in this run |", "|---|---|", *attribute_rows(ds.attrs), ""]
    return "\n".join(out)


def _json_kind(v) -> str:
    return {dict: "table", list: "list", str: "text", bool: "true/false", int: "integer",
            float: "number", type(None): "null"}.get(type(v), type(v).__name__)


def manifest_section(manifest: dict, description: str = "") -> str:
    out = ["## manifest.json", ""]
    if description:
        out += [description, ""]
    out += ["| key | kind | keys or value in this run |", "|---|---|---|"]
    for k, v in manifest.items():
        shown = ", ".join(f"`{x}`" for x in v) if isinstance(v, dict) else value_text(v)
        out.append(f"| `{k}` | {_json_kind(v)} | {cell(shown)} |")
    return "\n".join(out + [""])


def vtu_section(path: Path, description: str = "") -> str:
    import meshio
    m = meshio.read(path)
    out = [f"## {path.name}", ""]
    if description:
        out += [description, ""]
    cells = ", ".join(f"{c.data.shape[0]} {c.type}" for c in m.cells)
    out += [f"Points: {len(m.points)}; cells: {cells or 'none'} (this run).", "",
            "| array | on | components |", "|---|---|---|"]
    for name, a in m.point_data.items():
        out.append(f"| `{name}` | points | {1 if a.ndim == 1 else a.shape[1]} |")
    for name, blocks in m.cell_data.items():
        a = blocks[0]
        out.append(f"| `{name}` | cells | {1 if a.ndim == 1 else a.shape[1]} |")
    return "\n".join(out + [""])


def png_size(path: Path) -> tuple[int, int]:
    """(width, height) in pixels from the PNG header."""
    head = path.read_bytes()[:24]
    if head[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError(f"{path} is not a PNG file")
    return struct.unpack(">II", head[16:24])


def png_section(path: Path, description: str = "") -> str:
    w, h = png_size(path)
    out = [f"## {path.name}", ""]
    if description:
        out += [description, ""]
    return "\n".join(out + [f"PNG image, {w} × {h} pixels (this run).", ""])


def render(directory: Path, meta: dict) -> str:
    """The whole of docs/outputs.md for the run in ``directory``."""
    d = Path(directory)
    present = sorted(p.name for p in d.iterdir() if p.is_file() and not p.name.startswith("."))
    rest = [n for n in present if n not in ORDER]
    kind = lambda n: (0 if n.endswith(".vtu") else 1 if n.endswith(".png") else 2, n)
    names = [n for n in ORDER if n in present] + sorted(rest, key=kind)
    case = meta["case"]
    head = [
        "# Output files",
        "",
        f"Generated by `bench/output_reference.py` on {meta['date']} ({meta['machine']}, "
        f"{meta['cpus']} cores) at git commit {meta['commit']}; do not edit by hand: run "
        "`python bench/output_reference.py` to regenerate it after an output changes.",
        "",
        f"`graindamp run` writes these files to `DIR/<case.name>/`. The tables come from a run of a "
        f"tiny case with all three physics ({case['particles']['count']} balls, fidelity "
        f"{case['case']['fidelity']}, {case['drive']['transient_periods']} transient + "
        f"{case['drive']['analysis_periods']} analysis periods at {case['drive']['frequency']:g} Hz, "
        f"acoustic.method = \"{case['acoustic']['method']}\", {case['thermal']['duration']:g} s of heat; "
        f"{meta['wall']:.0f} s here), so the sizes and values are that run's. A case without "
        "`thermal` writes no thermal.nc, container.vtu, container.pvd or ir_outer_surface.png and no `heat_*` variables "
        "in energy.nc; one without `acoustic` no acoustic.nc and no `acoustic_energy`; with "
        "`acoustic.method = \"analytic\"` acoustic.nc has no `field_ratio`, `level_iso3744` or "
        "`level_near_field_mic` (its `level_1m` and `level_near_10mm` are there either way); with "
        "`acoustic.wall_model` other than \"modal\" (the default where the cup allows it, as here) it has "
        "no `wall_velocity_psd`, `wall_velocity_psd_surface`, `modal_kinetic_energy` and no `mode` or "
        "`outer_face` coordinates. "
        "A share or ratio whose physics did not run is NaN, and so is every share of a window that is not "
        "steady (this one is too short: `share_reason` says so). `docs/physics.md` says what each "
        "quantity means; in Python, `graindamp.load_result(DIR)` opens them all.",
        "",
        "The NetCDF files follow CF-1.10 (tests/coupling/cf_rules.py states the rules they are "
        "checked against): every variable has `units` in UDUNITS-2 spelling (\"1\" when "
        "dimensionless; levels `dB` with the quantity they refer to in `reference`, e.g. \"1 pW\"), "
        "or is a text or a flag (`flag_values`, `flag_meanings`); every coordinate has a "
        "`long_name`; numbers are scalar variables, global attributes hold texts (and the seed). "
        "A sweep's sweep.nc stacks the points' energy.nc variables along the swept axes, which "
        "carry their case key's units, with `steady` and `converged` per point (fill value -1 "
        "where a point has no verdict) and `vibration_state` as text.",
        "",
        "Files: " + ", ".join(f"[{n}](#{n.replace('.', '')})" for n in names) + ".",
        "",
    ]
    body = []
    for n in names:
        p = d / n
        desc = FILES.get(n, "")
        if n.endswith(".nc"):
            body.append(dataset_section(n, xr.load_dataset(p), desc))
        elif n == "manifest.json":
            body.append(manifest_section(json.loads(p.read_text()), desc))
        elif n.endswith(".vtu"):
            body.append(vtu_section(p, desc))
        elif n.endswith(".png"):
            body.append(png_section(p, desc))
        else:
            body.append(f"## {n}\n\n{desc}\n")
    return "\n".join(head) + "\n" + "\n".join(body)


def run(out: Path) -> tuple[Path, float]:
    from coupling.case import resolve_case
    from coupling.pipeline import run_case
    t0 = time.perf_counter()
    r = run_case(resolve_case(CASE), out, progress=False)
    return r.directory, time.perf_counter() - t0


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=DOC, help="the Markdown file to write (default docs/outputs.md)")
    p.add_argument("--keep", type=Path, default=None, help="run into this folder and keep it")
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="graindamp_outputs_") as tmp:
        directory, wall = run(args.keep if args.keep is not None else Path(tmp))
        meta = {"date": datetime.date.today().isoformat(), "machine": platform.machine(),
                "cpus": os.cpu_count(), "commit": _provenance.commit(exclude=("docs/outputs.md",)), "case": CASE, "wall": wall}
        text = render(directory, meta)
    args.out.write_text(text)
    print(f"wrote {args.out} ({wall:.0f} s run)")


if __name__ == "__main__":
    main()
