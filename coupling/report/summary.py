"""``graindamp report DIR``: figures and a summary page from the outputs already on disk.

Nothing is recomputed: the report reads what ``run`` (or ``sweep``) wrote and draws it,
so it can be re-made after the plotting changes, on another machine, or for an old run.
It writes into ``DIR/report/``: the figures, ``summary.md`` and ``summary.html`` (the same
content; the HTML embeds the figures by relative path, so the folder can be moved).

A run directory holds energy.nc (and dem.nc, manifest.json, possibly thermal.nc,
acoustic.nc, frames.nc). Each figure is drawn when its input exists and is skipped
otherwise; the summary lists what was skipped and why, so that a missing figure is never
silent. A sweep directory holds sweep.nc: the swept parameters as dimensions, the
energy.nc variables and a string ``vibration_state`` per point.

An input that exists but cannot be read (a corrupt or truncated NetCDF file, a manifest.json
that is not a JSON object) is a coupling.output.run_folder.OutputError naming the file.
"""

from __future__ import annotations

import html
import json
import math
from pathlib import Path
import re

import numpy as np
import xarray as xr

from coupling.report import figures as rf
from coupling.report.modes_figure import modal_figures
from coupling.output import cf
from coupling.output.files import atomic_write
from coupling.output.run_folder import OutputError

REPORT_DIR = "report"


class NotAReportDirectory(ValueError):
    """The directory holds neither a run's energy.nc nor a sweep's sweep.nc."""


def _unreadable(path: Path, exc: Exception) -> OutputError:
    text = getattr(exc, "strerror", None) or str(exc)
    if "did not find a match in any of xarray's" in text:  # no backend recognises the bytes
        text = "not a NetCDF file"
    text = " ".join(text.split())
    return OutputError(path, f"cannot read ({text[:160]})")


def _load(path: Path) -> xr.Dataset:
    """A NetCDF output; one that cannot be read (corrupt, truncated) is an OutputError naming it."""
    try:
        return xr.load_dataset(path)
    except (OSError, ValueError, RuntimeError) as exc:
        raise _unreadable(path, exc) from None


def _manifest(path: Path) -> dict:
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:  # JSONDecodeError and UnicodeDecodeError are ValueErrors
        raise _unreadable(path, exc) from None
    if not isinstance(manifest, dict):
        raise OutputError(path, "cannot read (not a JSON object)")
    return manifest


def _open(path: Path):
    return _load(path) if path.exists() else None


def _num(x, unit: str = "", digits: int = 4) -> str:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return str(x)
    if not math.isfinite(v):
        return "n/a"
    return f"{v:.{digits}g}" + (f" {unit}" if unit and unit != "1" else "")


def _pct(x) -> str:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return str(x)
    return f"{100.0 * v:.2f} %" if math.isfinite(v) else "n/a"


def _pm(x, hw) -> str:
    """A share and its 95 % half-width in per cent: '41.20 ± 0.35 %' (no half-width: as _pct)."""
    try:
        v, h = float(x), float(hw)
    except (TypeError, ValueError):
        return _pct(x)
    if not math.isfinite(v) or not math.isfinite(h):
        return _pct(v)
    return f"{100.0 * v:.2f} ± {100.0 * h:.2f} %"


def share_mark(reason: str) -> str:
    """What a table shows in place of a share that is undefined: 'n/a (reason)'."""
    return f"n/a ({reason})" if reason else "n/a"


def distribution_rows(e: xr.Dataset) -> list[list[str]]:
    """The ledger's energy distribution of one window: each row with its 95 % interval, the
    collision share by mechanism and contact, the springs' release, the thermal share, the closure."""
    if "share" not in e or "form" not in e.share.dims:
        return []
    reason = str(e.attrs.get("share_reason", ""))
    hw = e.get("share_half_width")
    cell = lambda v, h: share_mark(reason) if reason else _pm(v, h)
    rows = [[str(f).replace("_", " "), cell(e.share.sel(form=f), hw.sel(form=f) if hw is not None else math.nan)]
            for f in e.share.form.values]
    rows.append(["sum of the rows", share_mark(reason) if reason else _pct(float(e.share.sum()))])
    if "collision_share" in e:
        c, ch = e.collision_share, e.get("collision_share_half_width")
        for m in c.mechanism.values:
            for k in c.contact.values:
                h = ch.sel(mechanism=m, contact=k) if ch is not None else math.nan
                rows.append([f"  collision: {str(m).replace('_', ' ')}, {rf.CONTACT_LABELS.get(str(k), str(k))}",
                             cell(c.sel(mechanism=m, contact=k), h)])
    for name, label in (("spring_release_share", "released by the tangential springs (a source, not a row)"),
                        ("thermal_share", "thermal: still stored as heat (part of collision)")):
        if name in e:
            rows.append([label, share_mark(reason) if reason else _pct(e[name])])
    if "closure_relative" in e:
        rows.append(["closure residual / input work (inside other)", _num(e.closure_relative, digits=3)])
    return rows


def paper_ratio_rows(e: xr.Dataset) -> list[list[str]]:
    """The paper's ratios under their own names (coupling.analysis.paper_ratios)."""
    out = []
    for name, label in (("loss_factor", "loss factor cot φ (eq. 19)"),
                        ("paper_acoustic_ratio", "Q_A / Q (eq. 28)"),
                        ("paper_thermal_ratio", "Q_H / Q (eq. 36)")):
        if name in e:
            out.append([label, _num(e[name], digits=3)])
    return out


def _inline(text: str) -> str:
    """The two bits of Markdown the summary uses (**bold**, `code`) as HTML."""
    t = html.escape(text)
    t = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", t)
    return re.sub(r"`(.+?)`", r"<code>\1</code>", t)


class _Page:
    """Blocks of a summary, rendered to Markdown and to HTML from the same content."""

    def __init__(self):
        self.blocks = []

    def h(self, level: int, text: str):
        self.blocks.append(("h", level, text))

    def p(self, text: str):
        self.blocks.append(("p", text))

    def items(self, items):
        items = list(items)
        if items:
            self.blocks.append(("ul", items))

    def table(self, header, rows):
        self.blocks.append(("table", [str(h) for h in header], [[str(c) for c in r] for r in rows]))

    def image(self, name: str, caption: str):
        self.blocks.append(("img", name, caption))

    def markdown(self) -> str:
        out = []
        for b in self.blocks:
            if b[0] == "h":
                out.append("#" * b[1] + " " + b[2])
            elif b[0] == "p":
                out.append(b[1])
            elif b[0] == "ul":
                out.append("\n".join(f"- {i}" for i in b[1]))
            elif b[0] == "table":
                esc = lambda c: c.replace("|", "\\|")
                out.append("\n".join(["| " + " | ".join(esc(c) for c in b[1]) + " |",
                                      "|" + "---|" * len(b[1])]
                                     + ["| " + " | ".join(esc(c) for c in r) + " |" for r in b[2]]))
            elif b[0] == "img":
                out.append(f"![{b[2]}]({b[1]})\n\n*{b[2]}*")
        return "\n\n".join(out) + "\n"

    def html(self, title: str) -> str:
        e = html.escape
        out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
               f"<title>{e(title)}</title>",
               "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em}"
               "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:3px 8px;"
               "text-align:left}th{background:#eee}img{max-width:100%}figure{margin:1.5em 0}"
               "figcaption{font-style:italic;color:#444}</style></head><body>"]
        for b in self.blocks:
            if b[0] == "h":
                out.append(f"<h{b[1]}>{e(b[2])}</h{b[1]}>")
            elif b[0] == "p":
                out.append(f"<p>{_inline(b[1])}</p>")
            elif b[0] == "ul":
                out.append("<ul>" + "".join(f"<li>{_inline(i)}</li>" for i in b[1]) + "</ul>")
            elif b[0] == "table":
                out.append("<table><tr>" + "".join(f"<th>{e(c)}</th>" for c in b[1]) + "</tr>"
                           + "".join("<tr>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>" for r in b[2])
                           + "</table>")
            elif b[0] == "img":
                out.append(f'<figure><img src="{e(b[1])}" alt="{e(b[2])}"><figcaption>{e(b[2])}'
                           "</figcaption></figure>")
        out.append("</body></html>")
        return "\n".join(out) + "\n"


def _write_text(text: str, path: Path) -> Path:
    def w(tmp):
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
    atomic_write(path, w)
    return path


def _finish(page: _Page, out: Path, title: str, written: list[Path]) -> list[Path]:
    written.append(_write_text(page.markdown(), out / "summary.md"))
    written.append(_write_text(page.html(title), out / "summary.html"))
    return written


def make_report(directory) -> list[Path]:
    """Figures and summary.md / summary.html for a run or a sweep directory; returns the
    files written (all under DIR/report/). Raises NotAReportDirectory otherwise."""
    d = Path(directory)
    if not d.is_dir():
        raise NotAReportDirectory(f"{d}: no such directory")
    if (d / "sweep.nc").exists():
        return _sweep_report(d)
    if (d / "energy.nc").exists():
        return _run_report(d)
    if (d / "manifest.json").exists():
        status = _manifest(d / "manifest.json").get("status", "unknown")
        raise NotAReportDirectory(f"{d}: the run did not finish (manifest status {status!r}): no energy.nc to report")
    raise NotAReportDirectory(f"{d}: not a run directory (no energy.nc) nor a sweep directory (no sweep.nc)")


# ------------------------------------------------------------------------ one run

def _case_rows(case: dict, manifest: dict, energy: xr.Dataset) -> list[list[str]]:
    p, c, dr = case.get("particles", {}), case.get("container", {}), case.get("drive", {})
    n = manifest.get("dem", {}).get("particles", p.get("count"))
    rows = [["physics", ", ".join(case.get("physics", manifest.get("physics", [])))],
            ["fidelity", str(case.get("fidelity", energy.attrs.get("fidelity", "")))],
            ["seed", str(manifest.get("seed", energy.attrs.get("seed", "")))]]
    if p:
        rows.append(["particles", f"N = {n} × {p.get('material', '')}, d = {_num(p.get('diameter', float('nan')) * 1e3, 'mm')}, "
                                  f"total mass {_num(p.get('total_mass', float('nan')), 'kg')}"])
    if c:
        rows.append(["container", f"{c.get('material', '')}, inner Φ {_num(c.get('inner_diameter', float('nan')) * 1e3, 'mm')} × "
                                  f"{_num(c.get('inner_height', float('nan')) * 1e3, 'mm')}, wall "
                                  f"{_num(c.get('wall_thickness', float('nan')) * 1e3, 'mm')}, "
                                  f"{'lid' if c.get('lid', True) else 'open top'}"])
    if dr:
        rows.append(["drive", f"f = {_num(dr.get('frequency'), 'Hz')}, Γ = {_num(dr.get('gamma'))}, "
                              f"A = {_num(dr.get('amplitude'), 'm')}; {_used(dr, energy, 'transient_periods')} transient + "
                              f"{_used(dr, energy, 'analysis_periods')} analysis periods"])
    if "steady" in energy:
        rows.append(["steadiness", f"steady = {int(energy.steady)}, converged = {int(energy.converged)}"
                                   + (f": {energy.steady_reason.values}" if str(energy.steady_reason.values) else "")])
    return rows


def _used(drive: dict, energy: xr.Dataset, key: str) -> str:
    """The periods a run used, and "auto" where the case asked for it."""
    asked = drive.get(key)
    if key in energy and asked == "auto":
        return f"{int(energy[key])} (auto)"
    return str(asked)


def _energy_rows(e: xr.Dataset) -> list[list[str]]:
    w_in = float(e.input_work)
    hw = float(e.input_power_half_width) if "input_power_half_width" in e else math.nan
    rows = [["input work W_in", _num(w_in, "J"), "over the analysis window"],
            ["input power", _num(e.input_power, "W") + (f" ± {_num(hw, 'W', 2)}" if math.isfinite(hw) else ""),
             "ledger, W_in / window (± 95 % half-width over response blocks)"]]
    for name, unit, note in (("input_power_eq15", "W", "paper eq. 15"), ("loss_factor", "1", "paper eq. 19"),
                             ("dynamic_mass", "kg", "paper eq. 18")):
        if name in e:
            rows.append([name.replace("_", " "), _num(e[name], unit), note])
    diss = e.dissipation
    rows.append(["dissipation, total", _num(float(diss.sum()), "J"), f"{_pct(float(diss.sum()) / w_in) if w_in else 'n/a'} of W_in"])
    for c in diss.contact.values:
        v = float(diss.sel(contact=c).sum())
        rows.append([f"dissipation, {rf.CONTACT_LABELS.get(str(c), str(c))}", _num(v, "J"),
                     f"{_pct(v / w_in) if w_in else 'n/a'} of W_in"])
    for m in diss.mechanism.values:
        v = float(diss.sel(mechanism=m).sum())
        rows.append([f"dissipation, {str(m).replace('_', ' ')}", _num(v, "J"),
                     f"{_pct(v / w_in) if w_in else 'n/a'} of W_in"])
    if "air_drag" in e and float(e.air_drag) != 0.0:
        rows.append(["air drag", _num(e.air_drag, "J"), f"{_pct(float(e.air_drag) / w_in) if w_in else 'n/a'} of W_in"])
    rows.append(["stored energy change", _num(e.stored_energy_change, "J"), "kinetic + potential + elastic"])
    rows.append(["closure residual", _num(e.closure_residual, "J"),
                 f"{_num(e.closure_relative) if 'closure_relative' in e else 'n/a'} of W_in"])
    heat = (("heat_generated", "J", "heat put into the heat model"), ("heat_stored", "J", ""),
            ("heat_convected", "J", ""), ("heat_radiated", "J", ""),
            ("heat_stored_paper", "J", "Q_H as the paper measures it"),
            ("alpha_h_paper", "1", "thermal share, paper eq. 36"),
            ("alpha_h_budget", "1", "thermal share, whole heat budget"),
            ("heat_source_scale", "1", "heat sources over the window's booked heat (far from 1: not steady)"),
            ("thermal_time_constant", "s", "heat capacity / outer conductance at the end"))
    for name, unit, note in heat:
        if name in e:
            rows.append([name.replace("_", " "), _num(e[name], unit), note])
    if "acoustic_energy" in e:
        a = e.acoustic_energy
        if "path" in a.dims:
            for p in a.path.values:
                rows.append([f"sound energy, {p} path", _num(float(a.sel(path=p).sum()), "J"), "all bands"])
        else:
            rows.append(["sound energy", _num(float(a.sum()), "J"), "all bands"])
    return rows


# the classifier's measures (coupling.analysis.states) with what they are measured in; one not
# listed here shows the unit of its variable
STATE_METRICS = {
    "shaking_strength": ("shaking strength S", "= (Aω)²/(g d), dimensionless"),
    "flight_fraction": ("flight", "of the window with the bed in free fall"),
    "temperature_ratio": ("granular temperature", "× (Aω)²"),
    "granular_temperature": ("T_g", "m²/s²"),
    "lift": ("lift of the centre of mass", "particle diameters"),
    "lift_over_amplitude": ("lift of the centre of mass", "drive amplitudes A"),
    "enduring_coordination": ("enduring coordination", "pairs per particle"),
    "geometric_coordination": ("geometric coordination", "pairs per particle"),
    "packing_half_period": ("packing fraction at phase 0.5", "(volume fraction)"),
    "ke_top_ratio": ("kinetic energy per particle of the top tenth", "× the bed's"),
    "period_multiple": ("response period", "drive periods"),
    "coordination": ("coordination", "contacts per particle"),
}


def _state_text(e: xr.Dataset) -> str:
    state = cf.text(e, "vibration_state", "") or None
    if state is None:
        return "vibration state: not classified (no drive, or an analysis window too short)"
    # scalar variables; attributes in files written before numbers were variables
    names = [k for k in (*e.data_vars, *e.attrs) if k.startswith("state_")]
    metrics = {k[len("state_"):]: cf.number(e, k) for k in dict.fromkeys(names)}

    def unit(key):
        if key in STATE_METRICS:
            return " " + STATE_METRICS[key][1]
        u = str(e[f"state_{key}"].attrs.get("units", "1")) if f"state_{key}" in e.data_vars else "1"
        return f" {u}" if u != "1" else " (dimensionless)"

    shown = ", ".join(f"{STATE_METRICS.get(k, (k.replace('_', ' '), ''))[0]} {_num(v, digits=3)}{unit(k)}"
                      for k, v in metrics.items())
    return f"vibration state: **{state}**" + (f" ({shown})" if shown else "")


def _verdict_text(e: xr.Dataset) -> str:
    """The window's steadiness, as the shares read it (coupling.analysis.blocks.window_verdict)."""
    from coupling.analysis.blocks import window_verdict
    v = window_verdict(e)
    if v.steady:
        return f"analysis window: **steady** (response period {v.multiple} drive period(s))"
    return f"analysis window: **not steady**: {v.reason}; its shares are not a distribution"


def _sound_rows(acoustic: xr.Dataset | None) -> list[list[str]]:
    """L_W and L_WA by path and in total, from acoustic.nc."""
    if acoustic is None:
        return []
    db = lambda x: f"{float(x):.1f} dB re 1 pW" if math.isfinite(float(x)) else "n/a"
    rows = []
    if "sound_power_level" in acoustic:
        for p in acoustic.path.values:
            rows.append([f"L_W, {p} path", db(acoustic.sound_power_level.sel(path=p)),
                         "all bands, paper eq. 25"])
    if "sound_power_level_a" in acoustic:
        for p in acoustic.path.values:
            rows.append([f"L_WA, {p} path", db(acoustic.sound_power_level_a.sel(path=p)),
                         "A-weighted, 20 Hz-20 kHz"])
        rows.append(["L_WA, both paths", db(acoustic.sound_power_level_a_total),
                     "A-weighted, 20 Hz-20 kHz"])
    return rows


def _run_report(d: Path) -> list[Path]:
    out = d / REPORT_DIR
    out.mkdir(parents=True, exist_ok=True)
    energy = _load(d / "energy.nc")
    manifest = _manifest(d / "manifest.json") if (d / "manifest.json").exists() else {}
    case = manifest.get("case", {})
    name = case.get("name", energy.attrs.get("case", d.name))
    dr = case.get("drive", {})
    head = name + (f": {dr['frequency']:g} Hz, Γ = {dr['gamma']:.3g}" if "frequency" in dr and "gamma" in dr else "")
    dem = _open(d / "dem.nc")
    thermal = _open(d / "thermal.nc")
    acoustic = _open(d / "acoustic.nc")
    frames = _open(d / "frames.nc")
    written: list[Path] = []
    figures: list[tuple[str, str]] = []
    skipped: list[str] = []

    def fig(path: Path, caption: str):
        written.append(path)
        figures.append((path.name, caption))

    if dem is not None and "ke_profile_translational" in dem:
        from coupling.output.figures import ke_profile_figure
        fig(ke_profile_figure(dem, out / "ke_profile.png", head),
            "kinetic energy per particle against height at the recorded phases (paper Fig. 2)")
    else:
        skipped.append("kinetic energy against height: " + ("no dem.nc" if dem is None else
                                                            "dem.nc has no ke_profile_* variables"))
    fig(rf.ledger_figure(energy, out / "ledger.png", head),
        "where the input work of the analysis window went: dissipation by mechanism and contact, "
        "stored energy and the closure residual")
    if "share" in energy and energy.share.dims == ("form",):
        fig(rf.share_figure(energy, out / "shares.png", head),
            "energy distribution of the window, ledger rows with 95 % intervals; hatched: the part of "
            "collision still stored as heat (paper Fig. 5d)")
    else:
        skipped.append("share bars (paper Fig. 5d): energy.nc has no `share` variable with dim (form)")
    if any(name in energy for name, _, _ in rf.PAPER_RATIOS):
        fig(rf.paper_ratio_figure(energy, out / "paper_ratios.png", head),
            "the paper's ratios cot φ (eq. 19), Q_A/Q (eq. 28) and Q_H/Q (eq. 36), Q its eq. 38 input energy: "
            "ratios on a log axis, not shares of the input work")
    else:
        skipped.append("the paper's ratios: energy.nc has none of loss_factor, paper_acoustic_ratio, paper_thermal_ratio")
    if acoustic is None:
        skipped.append("sound spectra: no acoustic.nc (the case's physics has no \"acoustic\", or its stage did not run)")
    elif "spectrum" in acoustic or "band_energy" in acoustic:
        fig(rf.spectra_figure(acoustic, out / "sound_spectra.png", head),
            "radiated sound by path (particles, wall): one-third-octave levels and band energies"
            + ("; the balls' force on each wall, narrow band, with the drive's harmonics"
               if "wall_force_level" in acoustic else "")
            + ("; the sound power each wall radiates, narrow band" if "narrowband_power_level" in acoustic else ""))
        if "spectrum" not in acoustic:
            skipped.append("sound spectrum lines: acoustic.nc has no `spectrum` (band energies drawn)")
        if "band_energy" not in acoustic:
            skipped.append("sound band bars: acoustic.nc has no `band_energy` (spectra drawn)")
    else:
        skipped.append("sound spectra: acoustic.nc has neither `spectrum` nor `band_energy`")
    drawn, not_drawn = modal_figures(acoustic, case, out, head)
    for path, caption in drawn:
        fig(path, caption)
    skipped += not_drawn
    if thermal is None:
        skipped.append("temperatures and IR maps: no thermal.nc (the case's physics has no \"thermal\")")
    else:
        from thermal.instruments import save_ir_png
        fig(rf.temperature_figure(thermal, out / "temperature.png", head),
            "temperatures over the heat run: particles, the two virtual probes, container, interior air")
        if "ir_outer_side" in thermal:
            fig(save_ir_png(thermal.ir_outer_side, out / "ir_outer_surface.png",
                            f"{name}: outer side wall at the end"),
                "virtual IR camera: the container's outer side wall, unrolled, at the end of the heat run")
        else:
            skipped.append("outer-wall IR map: thermal.nc has no `ir_outer_side`")
        if "ir_bed_top" in thermal:
            fig(save_ir_png(thermal.ir_bed_top, out / "ir_bed_top.png", f"{name}: bed top, lid open"),
                "virtual IR camera with the lid open: the top of the bed at the end (the paper's view)")
    if frames is None:
        skipped.append("camera: no frames.nc (a run from before the frame recorder)")
    elif frames.sizes.get("frame", 0) == 0:
        skipped.append("camera: frames.nc holds no frames")
    else:
        from coupling.report.camera import camera_gif, camera_strip, frame_rate
        rate = frame_rate(frames)
        fig(camera_gif(frames, out / "camera.gif", title=head),
            f"virtual side-view high-speed camera over one drive period ({frames.sizes['frame']} frames, "
            f"{rate:.0f} frames/s); colour: translational kinetic energy, log scale")
        fig(camera_strip(frames, out / "camera_strip.png", title=head),
            "camera frames across one drive period")

    page = _Page()
    page.h(1, f"graindamp report: {name}")
    page.p(_state_text(energy))
    if "share" in energy or "steady" in energy.variables or "steady" in energy.attrs:
        page.p(_verdict_text(energy))
    page.items(f"**warning**: {w}" for w in case.get("warnings", ()))
    page.h(2, "Case")
    page.table(["", ""], _case_rows(case, manifest, energy))
    page.h(2, "Key numbers")
    page.table(["quantity", "value", "note"], _energy_rows(energy) + _sound_rows(acoustic))
    dist = distribution_rows(energy)
    if dist:
        page.h(3, "Energy distribution (share of the energy supplied, ± 95 % half-width)")
        page.table(["row", "share"], dist)
        page.items(f"{k[len('definition_'):].replace('_', ' ')}: {v}" for k, v in energy.share.attrs.items()
                   if k.startswith("definition_"))
    ratios = paper_ratio_rows(energy)
    if ratios:
        page.h(3, "The paper's ratios (not a distribution: they need not lie in 0–1 nor sum to 1)")
        page.table(["ratio", "value"], ratios)
    vtu = [f for f in ("particles.vtu", "container.vtu") if (d / f).exists()]
    if vtu:
        page.p("ParaView snapshots in the run directory: " + ", ".join(vtu)
               + " (container frame, metres; particles: Point Gaussian scaled by `radius`).")
    _figures_section(page, figures, skipped)
    return _finish(page, out, f"graindamp report: {name}", written)


def _figures_section(page, figures, skipped):
    page.h(2, "Figures")
    for fname, caption in figures:
        page.image(fname, caption)
    if skipped:
        page.h(2, "Not drawn")
        page.items(skipped)


# ------------------------------------------------------------------------ a sweep

def _sweep_report(d: Path) -> list[Path]:
    out = d / REPORT_DIR
    out.mkdir(parents=True, exist_ok=True)
    sweep = _load(d / "sweep.nc")
    dims = rf.swept_dims(sweep)
    name = sweep.attrs.get("sweep", sweep.attrs.get("name", d.name))
    written: list[Path] = []
    figures: list[tuple[str, str]] = []
    skipped: list[str] = []
    if "vibration_state" in sweep and dims:
        p = rf.state_map_figure(sweep, out / "state_map.png", f"{name}: vibration states")
        written.append(p)
        figures.append((p.name, "vibration state of every sweep point (regime map over the swept parameters)"))
    else:
        skipped.append("state map: sweep.nc has no `vibration_state`" if "vibration_state" not in sweep
                       else "state map: sweep.nc has no swept dimensions")
    if "share" in sweep and "form" in sweep.share.dims:
        p = rf.sweep_share_figure(sweep, out / "shares.png", f"{name}: energy distribution")
        written.append(p)
        figures.append((p.name, "energy distribution at every sweep point with 95 % intervals "
                                "(paper Fig. 6/7)"))
    else:
        skipped.append("share bars (paper Fig. 6/7): sweep.nc has no `share` variable with dim (form)")

    page = _Page()
    page.h(1, f"graindamp sweep report: {name}")
    page.p("swept: " + ", ".join(f"{dim} ({sweep.sizes[dim]} values: "
                                 + ", ".join(str(v) for v in sweep[dim].values) + ")" for dim in dims))
    cols = [("vibration state", "vibration_state", None), ("input power", "input_power", "W"),
            ("loss factor", "loss_factor", "1"), ("closure", "closure_relative", "1")]
    cols = [c for c in cols if c[1] in sweep]
    share_cols = []
    if "share" in sweep and "form" in sweep.share.dims:
        share_cols = [str(f) for f in sweep.share.form.values]
    header = list(dims) + [c[0] + (f" ({c[2]})" if c[2] and c[2] != "1" else "") for c in cols] \
        + [f"{f.replace('_', ' ')} share" for f in share_cols]
    rows = []
    for idx in np.ndindex(*[sweep.sizes[dim] for dim in dims]):
        sel = dict(zip(dims, idx))
        row = [f"{sweep[dim].values[i]:g}" if np.issubdtype(sweep[dim].dtype, np.number)
               else str(sweep[dim].values[i]) for dim, i in sel.items()]
        for _, var, unit in cols:
            v = sweep[var].isel(sel).values
            if var == "vibration_state" and not str(v):
                status = str(sweep["status"].isel(sel).values) if "status" in sweep else ""
                row.append("no result" + (f" ({status})" if status else ""))
            else:
                row.append(str(v) if unit is None else _num(v))
        reason = str(sweep.share_reason.isel(sel).values) if "share_reason" in sweep else ""
        hw = sweep.get("share_half_width")
        for f in share_cols:
            v = sweep.share.isel(sel).sel(form=f)
            row.append(share_mark(reason) if reason and not np.isfinite(float(v))
                       else _pm(v, hw.isel(sel).sel(form=f) if hw is not None else math.nan))
        rows.append(row)
    page.h(2, "Points")
    page.table(header, rows)
    if "vibration_state" in sweep:
        labels, counts = np.unique(np.asarray(sweep.vibration_state.values).astype(str), return_counts=True)
        page.p("states: " + ", ".join(f"{lab or 'no result'} × {c}" for lab, c in zip(labels, counts)))
    _figures_section(page, figures, skipped)
    return _finish(page, out, f"graindamp sweep report: {name}", written)
