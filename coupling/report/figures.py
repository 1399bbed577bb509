"""Figures of ``graindamp report`` (coupling.report.summary): each takes Datasets, writes one PNG
atomically and returns its path. Energies in J, powers in W, shares as fractions of the
input energy shown in per cent, temperatures in °C on the axes (K in the files)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
from matplotlib.colors import ListedColormap  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from coupling.output.figures import save_figure  # noqa: E402

FORM_COLOURS = {"collision": "tab:blue", "acoustic": "tab:orange", "air_drag": "tab:cyan",
                "spring_exchange": "tab:olive",
                "thermal": "tab:red", "other": "tab:gray"}
CONTACT_LABELS = {"particle_particle": "particle–particle", "particle_wall": "particle–wall"}
STATES = ["solid-like", "micro-vibration", "intermediate", "strong", "gas-like"]
STATE_COLOURS = ["#4c72b0", "#64b5cd", "#55a868", "#dd8452", "#c44e52"]
MISSING_COLOUR = "#d9d9d9"


def _label(s: str) -> str:
    return str(s).replace("_", " ")


def _stack(ax, x: float, parts, width: float = 0.6, legend: bool = True):
    """One stacked bar at x: positive parts upwards from 0, negative parts downwards, so a
    negative term (energy released, a share over 100 %) is visible instead of hiding
    inside the stack. ``parts``: (label, value, colour)."""
    up = down = 0.0
    for label, value, colour in parts:
        if not np.isfinite(value) or value == 0.0:
            continue
        base = up if value > 0 else down
        ax.bar(x, value, width, bottom=base, color=colour, edgecolor="white", linewidth=0.5,
               label=label if legend else None)
        if value > 0:
            up += value
        else:
            down += value
    return up, down


def ledger_figure(energy: xr.Dataset, path, title: str = "") -> Path:
    """Dissipation by mechanism and contact, and the balance of the analysis window."""
    path = Path(path)
    diss = energy.dissipation
    w_in = float(energy.input_work)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10.0, 4.4), gridspec_kw={"width_ratios": [2.2, 1.0]})
    mech = [str(m) for m in diss.mechanism.values]
    contacts = [str(c) for c in diss.contact.values]
    x = np.arange(len(mech))
    w = 0.8 / max(len(contacts), 1)
    for j, c in enumerate(contacts):
        vals = diss.sel(contact=c).values
        bars = ax1.bar(x + (j - (len(contacts) - 1) / 2) * w, vals, w, label=CONTACT_LABELS.get(c, _label(c)))
        for b, v in zip(bars, vals):
            if w_in > 0 and np.isfinite(v):
                ax1.annotate(f"{100 * v / w_in:.1f} %", (b.get_x() + b.get_width() / 2, max(v, 0.0)),
                             ha="center", va="bottom", fontsize=7, xytext=(0, 2), textcoords="offset points")
    ax1.set_xticks(x, [_label(m) for m in mech])
    ax1.set_ylabel("energy dissipated over the window (J)")
    ax1.set_title("dissipation by mechanism (labels: % of the input work)", fontsize=9)
    ax1.legend(fontsize=8)
    ax1.grid(True, axis="y", alpha=0.3)

    parts = [(f"dissipation, {CONTACT_LABELS.get(c, _label(c))}", float(diss.sel(contact=c).sum()), col)
             for c, col in zip(contacts, ["tab:blue", "tab:orange"])]
    if "air_drag" in energy and float(energy.air_drag) != 0.0:
        parts.append(("air drag", float(energy.air_drag), "tab:cyan"))
    parts.append(("stored energy change", float(energy.stored_energy_change), "tab:purple"))
    if "spring_stiffness_exchange" in energy:
        parts.append(("tangential spring exchange", float(energy.spring_stiffness_exchange.sum()), "tab:olive"))
    parts.append(("closure residual", float(energy.closure_residual), "black"))
    ax2.bar(0, w_in, 0.6, color="tab:green", label="input work")
    _stack(ax2, 1, parts)
    ax2.axhline(0.0, color="black", lw=0.6)
    ax2.set_xticks([0, 1], ["in", "out"])
    ax2.set_ylabel("J")
    rel = float(energy.closure_relative) if "closure_relative" in energy else float("nan")
    ax2.set_title(f"balance: residual {float(energy.closure_residual):.3g} J ({rel:.2g} of input)", fontsize=9)
    ax2.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.12))
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)
    return path


def _forms(share: xr.DataArray):
    return [str(f) for f in share.form.values]


def _share_bar(ax, x: float, values: dict, errors: dict, thermal: float, width: float, legend: bool,
               labels: bool = False):
    """One window's distribution (fractions) as a stacked bar in per cent, each row's 95 %
    half-width as an error bar at the top of its segment, and the thermal share (part of
    collision, coupling.analysis.share) as a hatched bar inside the collision segment."""
    forms = list(values)
    parts = [(_label(f), 100.0 * values[f], FORM_COLOURS.get(f, f"C{k}")) for k, f in enumerate(forms)]
    _stack(ax, x, parts, width=width, legend=legend)
    up = 0.0
    for f, (lab, val, _) in zip(forms, parts):
        if not np.isfinite(val) or val <= 0:
            continue
        e = 100.0 * errors.get(f, np.nan)
        if np.isfinite(e) and e > 0:
            ax.errorbar(x + 0.25 * width, up + val, yerr=e, fmt="none", ecolor="black", elinewidth=0.8, capsize=2)
        if labels and val >= 4.0:
            ax.text(x, up + val / 2, f"{val:.1f}", ha="center", va="center", fontsize=7, color="white")
        up += val
    if np.isfinite(thermal) and thermal > 0 and np.isfinite(values.get("collision", np.nan)):
        t = 100.0 * thermal * values["collision"]
        ax.bar(x, t, width * 0.5, bottom=0.0, facecolor="none", edgecolor=FORM_COLOURS["thermal"], hatch="///",
               linewidth=1.0, label="thermal (part of collision)" if legend else None)


def _point(energy: xr.Dataset) -> tuple[dict, dict, float]:
    share = energy.share
    err = energy.get("share_half_width")
    values = {f: float(share.sel(form=f)) for f in _forms(share)}
    errors = {f: float(err.sel(form=f)) for f in _forms(share)} if err is not None else {}
    thermal = float(energy.thermal_share) if "thermal_share" in energy else float("nan")
    return values, errors, thermal


def share_figure(energy: xr.Dataset, path, title: str = "") -> Path:
    """The ledger's energy distribution of the window as one stacked bar with 95 % intervals
    (paper Fig. 5d's bar). The paper's own ratios are not a distribution: paper_ratio_figure
    draws them as ratios."""
    path = Path(path)
    fig, ax = plt.subplots(figsize=(4.8, 4.4))
    values, errors, thermal = _point(energy)
    _share_bar(ax, 0, values, errors, thermal, 0.6, legend=True, labels=True)
    reason = str(energy.attrs.get("share_reason", ""))
    if reason:
        ax.text(0, 50.0, "no distribution:\n" + reason[:120], ha="center", va="center", fontsize=7, wrap=True)
    ax.axhline(0.0, color="black", lw=0.6)
    ax.axhline(100.0, color="black", lw=0.6, ls=":")
    ax.set_xticks([0], ["ledger"])
    ax.set_xlim(-1.0, 1.0)
    ax.set_ylabel("share of the energy supplied (%)")
    ax.set_title(title or "energy distribution", fontsize=9)
    _dedup_legend(ax)
    ax.grid(True, axis="y", alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path)
    return path


# the paper's three ratios (coupling.analysis.paper_ratios): variable, symbol, definition
PAPER_RATIOS = (
    ("loss_factor", "α_c = cot φ", "eq. 19: φ the phase of the shaker force against the container velocity"),
    ("paper_acoustic_ratio", "α_a = Q_A / Q", "eq. 28: sound radiated over the window, over Q"),
    ("paper_thermal_ratio", "α_h = Q_H / Q", "eq. 36: heat stored as the paper measures it, over Q of the heat run"),
)


def paper_ratio_plot(energy: xr.Dataset):
    """The paper's ratios as what they are: dimensionless ratios on a log axis, with their 95 %
    intervals where energy.nc has a ``<name>_half_width``. A negative ratio is drawn at its
    magnitude with an open marker and says so; an undefined one is named. Returns the Figure;
    the markers are the Line2D with gid ``paper_ratios`` (x: |ratio|, in PAPER_RATIOS order,
    NaN where undefined)."""
    rows = [r for r in PAPER_RATIOS if r[0] in energy]
    values = np.array([float(energy[name]) for name, _, _ in rows])
    mag = np.where(np.isfinite(values) & (values != 0), np.abs(values), np.nan)
    y = np.arange(len(rows))[::-1]
    fig, ax = plt.subplots(figsize=(7.4, 1.0 + 0.75 * max(len(rows), 1)))
    ax.plot(mag, y, "o", color="tab:blue", ms=7, gid="paper_ratios", label="ratio")
    neg = np.isfinite(mag) & (values < 0)
    if neg.any():
        ax.plot(mag[neg], y[neg], "o", mfc="white", mec="tab:red", ms=7, label="negative: drawn at its magnitude")
    for k, (name, _, _) in enumerate(rows):
        hw = float(energy[name + "_half_width"]) if name + "_half_width" in energy else np.nan
        if np.isfinite(mag[k]) and np.isfinite(hw) and hw > 0:
            # a log axis has no zero: an interval reaching it is drawn to a thousandth of the value
            ax.errorbar(mag[k], y[k], xerr=[[min(hw, 0.999 * mag[k])], [hw]], fmt="none", ecolor="black",
                        elinewidth=0.9, capsize=3)
        text = "undefined" if not np.isfinite(values[k]) else f"{values[k]:.3g}" + (
            f" ± {hw:.2g}" if np.isfinite(hw) else "")
        ax.annotate(text, (mag[k] if np.isfinite(mag[k]) else 1.0, y[k]), xytext=(6, 6),
                    textcoords="offset points", fontsize=8)
    ax.set_xscale("log")
    finite = mag[np.isfinite(mag)]
    lo, hi = (finite.min(), finite.max()) if finite.size else (0.1, 10.0)
    ax.set_xlim(min(lo, 1.0) / 5.0, max(hi, 1.0) * 5.0)
    ax.axvline(1.0, color="0.5", lw=0.7, ls=":")
    ax.set_yticks(y, [f"{sym}  ({d.split(':')[0]})" for _, sym, d in rows])
    ax.set_ylim(-0.7, len(rows) - 0.3)
    ax.set_xlabel("ratio (dimensionless), log scale")
    note = [f"{sym}: {d}" for _, sym, d in rows]
    if "input_energy_paper" in energy:
        q, w = float(energy.input_energy_paper), float(energy.input_work) if "input_work" in energy else np.nan
        note.append(f"Q (eq. 38) = periods × ½ m_bed mean|v_c|² = {q:.3g} J over the window; the shaker's work "
                    f"W_in = {w:.3g} J (Q / W_in = {q / w if w else float('nan'):.3g})")
    note.append("ratios, not shares of the input work: they need not lie in 0–1 nor sum to 1")
    fig.text(0.01, -0.02, "\n".join(note), fontsize=6.5, va="top", wrap=True)
    ax.grid(True, which="both", axis="x", alpha=0.3)
    if neg.any():
        ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return fig


def paper_ratio_figure(energy: xr.Dataset, path, title: str = "") -> Path:
    """paper_ratio_plot written to ``path``."""
    path = Path(path)
    fig = paper_ratio_plot(energy)
    fig.axes[0].set_title(title or "the paper's ratios", fontsize=9)
    save_figure(fig, path)
    return path


def _dedup_legend(ax):
    handles, labels = ax.get_legend_handles_labels()
    seen = {}
    for h, lab in zip(handles, labels):
        seen.setdefault(lab, h)
    ax.legend(list(seen.values()), list(seen), fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))


def _path_axes(ax, xlabel: str, ylabel: str, title: str):
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)


def spectra_figure(acoustic: xr.Dataset, path, title: str = "") -> Path:
    """Sound power level per one-third-octave band by path (dB re 1 pW, with L_WA), band energies,
    and, when acoustic.nc has them, the narrow-band wall-force level and the narrow-band radiated
    sound power level, each with the drive's harmonics marked.

    Bands the spectrum does not resolve (narrower than its bin spacing) are left out and the
    lowest resolved band is named in the panel; so is a band of ``band_energy`` that lies
    below the spectrum's first bin above DC (its energy is an interpolation to the DC bin, not
    a measurement). An older acoustic.nc without one-third-octave levels is drawn as its energy
    spectral density."""
    path = Path(path)
    has_third = "third_octave_level" in acoustic
    has_spec = has_third or "spectrum" in acoustic
    has_band = "band_energy" in acoustic
    has_narrow = "wall_force_level" in acoustic
    has_radiated = "narrowband_power_level" in acoustic
    n = int(has_spec) + int(has_band)
    top = [f"p{k}" for k in range(n)]
    rows = [name for name, there in (("narrow", has_narrow), ("radiated", has_radiated)) if there]
    layout = [top] * bool(n) + [[name] * max(n, 1) for name in rows]
    fig, named = plt.subplot_mosaic(layout, figsize=(5.6 * max(n, 1), 4.2 * len(layout)))
    axes = [named[k] for k in top]
    if has_third:
        ax = axes.pop(0)
        lv = acoustic.third_octave_level
        ok = acoustic.third_octave_resolved.values.astype(bool)
        f = acoustic.third_octave.values[ok]
        for p in lv.path.values:
            y = lv.sel(path=p).values[ok]
            lwa = float(acoustic.sound_power_level_a.sel(path=p)) if "sound_power_level_a" in acoustic else np.nan
            ax.step(f, np.where(np.isfinite(y), y, np.nan), where="mid", lw=1.2,
                    label=f"{_label(p)} (L_WA {lwa:.1f} dB)" if np.isfinite(lwa) else _label(p))
        ax.set_xscale("log")
        if f.size:
            ax.axvline(20.0e3, color="0.5", lw=0.6, ls=":")
            ax.text(0.02, 0.02, f"bands from {f[0]:g} Hz (narrower ones are below the spectrum's resolution)",
                    transform=ax.transAxes, fontsize=7, color="0.3")
        _path_axes(ax, "one-third-octave band, nominal mid-band frequency (Hz)",
                   "sound power level per band (dB re 1 pW)", "sound power by path")
    elif has_spec:
        ax = axes.pop(0)
        s = acoustic.spectrum
        f = s.frequency.values
        for p in s.path.values:
            y = s.sel(path=p).values
            ok = (f > 0) & np.isfinite(y) & (y > 0)
            ax.loglog(f[ok], y[ok], lw=1.0, label=_label(p))
        _path_axes(ax, "frequency (Hz)", "power spectral density (W/Hz)", "sound by path")
    if has_band:
        _band_axes(axes.pop(0), acoustic)
    if has_narrow:
        narrowband_axes(named["narrow"], acoustic)
    if has_radiated:
        radiated_narrowband_axes(named["radiated"], acoustic)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)
    return path


def unresolved_bands(acoustic: xr.Dataset) -> np.ndarray:
    """Whether each band of ``band_energy`` lies below the spectrum's first bin above DC, or is
    narrower than its bins: its energy is then interpolated from the DC bin, not resolved."""
    b = acoustic.band_energy
    if "band_edges" not in acoustic or "frequency" not in acoustic.coords or acoustic.frequency.size < 2:
        return np.zeros(b.sizes["band"], dtype=bool)
    f = acoustic.frequency.values
    edges = np.concatenate([[0.0], acoustic.band_edges.values, [max(f[-1], acoustic.band_edges.values[-1])]])
    df = float(np.max(np.diff(f)))
    lo, hi = edges[:-1], edges[1:]
    return (hi <= f[1]) | (hi - lo < df)


def _band_axes(ax, acoustic: xr.Dataset):
    b = acoustic.band_energy
    bands = [str(x) for x in b.band.values]
    paths = [str(p) for p in b.path.values]
    x = np.arange(len(bands))
    w = 0.8 / max(len(paths), 1)
    hidden = unresolved_bands(acoustic)
    for j, p in enumerate(paths):
        vals = np.where(hidden, np.nan, b.sel(path=p).values)
        ax.bar(x + (j - (len(paths) - 1) / 2) * w, np.where(vals > 0, vals, np.nan), w, label=_label(p))
    df = float(np.max(np.diff(acoustic.frequency.values))) if hidden.any() else 0.0
    for k in np.flatnonzero(hidden):
        ax.text(x[k], 0.5, f"not resolved\n(bins of {df:g} Hz;\nsee the narrow band)", ha="center",
                va="center", fontsize=7, color="0.3", transform=ax.get_xaxis_transform())
    ax.set_xticks(x, bands, fontsize=7, rotation=20)
    if np.any(b.transpose("band", ...).values[~hidden] > 0):
        ax.set_yscale("log")
    ax.set_ylabel("radiated energy over the window (J)")
    ax.set_title("sound energy by band", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(True, axis="y", alpha=0.3)


def narrowband_axes(ax, acoustic: xr.Dataset):
    """The narrow-band wall-force level per wall (dB re 1 N, bins above DC) with the drive's
    harmonics marked; the mean (DC bin) and rms of each wall's force in the legend."""
    lv = acoustic.wall_force_level
    f = acoustic.narrowband_frequency.values
    fd = float(lv.attrs.get("drive_frequency", np.nan))
    df = float(lv.attrs.get("resolution", f[1] - f[0] if f.size > 1 else np.nan))
    pos = f > 0
    for w in lv.wall.values:
        y = lv.sel(wall=w).values
        if not np.isfinite(y).any():
            continue  # a wall the balls never touched (or an open top)
        mean = 10.0 ** (y[0] / 20.0) if f[0] == 0 and np.isfinite(y[0]) else np.nan
        rms = float(acoustic.wall_force_rms.sel(wall=w)) if "wall_force_rms" in acoustic else np.nan
        ax.plot(f[pos], y[pos], lw=0.9, label=f"{_label(w)} (mean {mean:.3g} N, rms {rms:.3g} N)")
    if np.isfinite(fd) and fd > 0 and f.size:
        k = np.arange(1, int(f[-1] // fd) + 1)
        ax.vlines(k * fd, 0, 1, transform=ax.get_xaxis_transform(), colors="0.6", lw=0.5, ls=":",
                  label=f"drive harmonics k·f, f = {fd:g} Hz")
    ax.set_xlim(0.0, float(f[-1]) if f.size else 1.0)
    ratio = f" = f/{fd / df:.3g}" if np.isfinite(fd) and fd > 0 and df > 0 else ""
    _path_axes(ax, "frequency (Hz)", "force level per bin (dB re 1 N)",
               f"balls' normal force on each wall, narrow band (bins of {df:.4g} Hz{ratio}, whole window)")


def radiated_narrowband_axes(ax, acoustic: xr.Dataset):
    """The narrow-band radiated sound power level per wall and of all walls (dB re 1 pW per bin)
    with the drive's harmonics marked; each curve's power summed over its bins in the legend."""
    lv = acoustic.narrowband_power_level
    f = acoustic.narrowband_frequency.values
    fd = float(lv.attrs.get("drive_frequency", np.nan))
    pos = f > 0
    curves = []
    if "narrowband_power_level_total" in acoustic:  # underneath: one wall often carries nearly all of it
        curves.append(("all walls", acoustic.narrowband_power_level_total.values,
                       float(acoustic.narrowband_power_total.sum()), dict(lw=2.4, color="0.65", zorder=1)))
    curves += [(_label(w), lv.sel(wall=w).values, float(acoustic.narrowband_power.sel(wall=w).sum()),
                dict(lw=0.8, zorder=2)) for w in lv.wall.values]
    top = -np.inf
    for name, y, total, style in curves:
        if not np.isfinite(y[pos]).any():
            continue  # a wall that radiates nothing (the clamped bottom, an open top)
        lw_total = 10 * np.log10(total / 1e-12) if total > 0 else np.nan
        ax.plot(f[pos], y[pos], label=f"{name} (L_W {lw_total:.1f} dB over these bins)", **style)
        top = max(top, float(np.nanmax(y[pos])))
    if np.isfinite(top):
        ax.set_ylim(top - 90.0, top + 5.0)  # below the walls' first modes the plate models fall as f^4
    if np.isfinite(fd) and fd > 0 and f.size:
        k = np.arange(1, int(f[-1] // fd) + 1)
        ax.vlines(k * fd, 0, 1, transform=ax.get_xaxis_transform(), colors="0.6", lw=0.5, ls=":",
                  label=f"drive harmonics k·f, f = {fd:g} Hz")
    ax.set_xlim(0.0, float(f[-1]) if f.size else 1.0)
    _path_axes(ax, "frequency (Hz)", "sound power level per bin (dB re 1 pW)",
               f"radiated sound power, narrow band ({lv.attrs.get('wall_model', '')} wall model, "
               "from each wall's total force)")


def temperature_figure(thermal: xr.Dataset, path, title: str = "") -> Path:
    """Temperatures over the heat run: particles (mean, range), probes, container, air."""
    path = Path(path)
    t = thermal.time.values
    scale, unit = (60.0, "min") if t.size and t.max() > 600 else (1.0, "s")
    tt = t / scale
    c = lambda name: thermal[name].values - 273.15
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    if "particle_temperature_mean" in thermal:
        ax.plot(tt, c("particle_temperature_mean"), color="black", lw=1.5, label="particles, mean")
        if "particle_temperature_min" in thermal and "particle_temperature_max" in thermal:
            ax.fill_between(tt, c("particle_temperature_min"), c("particle_temperature_max"), color="0.8",
                            label="particles, min–max")
    if "probe_temperature" in thermal:
        for p in thermal.probe.values:
            ax.plot(tt, thermal.probe_temperature.sel(probe=p).values - 273.15, lw=1.0, ls="--",
                    label=f"probe {p}")
    for name, label in (("container_temperature_mean", "container, mean"),
                        ("ir_surface_temperature_mean", "outer side wall (IR field), mean"),
                        ("air_temperature", "interior air")):
        if name in thermal:
            ax.plot(tt, c(name), lw=1.0, label=label)
    ax.set_xlabel(f"time of shaking ({unit})")
    ax.set_ylabel("temperature (°C)")
    ax.set_title(title or "temperatures", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path)
    return path


# ------------------------------------------------------------------------ sweeps

def swept_dims(sweep: xr.Dataset) -> list[str]:
    """The sweep's parameter dimensions: those of vibration_state, else of input_work."""
    for name in ("vibration_state", "input_work"):
        if name in sweep:
            return list(sweep[name].dims)
    return [d for d in sweep.dims if d not in ("view", "form", "mechanism", "contact", "band", "path")]


def _find(dims, word):
    return next((d for d in dims if word in d.lower()), None)


def map_axes(sweep: xr.Dataset):
    """(x dim, y dim or None) of the state map: frequency and gamma when swept."""
    dims = swept_dims(sweep)
    fx = _find(dims, "frequency")
    gy = _find(dims, "gamma")
    x = fx or (dims[0] if dims else None)
    y = gy if gy and gy != x else next((d for d in dims if d != x), None)
    return x, y


def axis_label(dim: str) -> str:
    """An axis title for a swept key: the quantity's symbol and unit, not the key's words."""
    d = dim.lower()
    if "frequency" in d:
        return "drive frequency f (Hz)"
    if "gamma" in d:
        return "reduced acceleration Γ = Aω²/g"
    if "diameter" in d:
        return "particle diameter d (m)"
    return _label(dim)


def _coord_label(dim: str, value) -> str:
    short = {"frequency": "f", "gamma": "Γ"}
    name = next((v for k, v in short.items() if k in dim.lower()), _label(dim.split("_")[-1]))
    unit = " Hz" if "frequency" in dim.lower() else ""
    try:
        return f"{name} = {float(value):g}{unit}"
    except (TypeError, ValueError):
        return f"{name} = {value}"


def state_codes(states: xr.DataArray) -> xr.DataArray:
    """Index into STATES of each label; -1 where the point has no (known) state."""
    lab = np.asarray(states.values).astype(str)
    codes = np.full(lab.shape, -1, dtype=int)
    for k, s in enumerate(STATES):
        codes[lab == s] = k
    return states.copy(data=codes)


def state_map_figure(sweep: xr.Dataset, path, title: str = "") -> Path:
    """The vibration state of every sweep point on the (f, Γ) grid (paper §8 regime map)."""
    path = Path(path)
    xd, yd = map_axes(sweep)
    st = sweep.vibration_state
    other = [d for d in st.dims if d not in (xd, yd)]
    if other:
        # a third swept parameter: the map shows its first value (the title says which)
        st = st.isel({d: 0 for d in other})
    st = st.transpose(*[d for d in (yd, xd) if d is not None])
    codes = state_codes(st).values
    labels = np.asarray(st.values).astype(str)
    if yd is None:
        codes, labels = codes[None, :], labels[None, :]
    ny, nx = codes.shape
    cmap = ListedColormap([MISSING_COLOUR] + STATE_COLOURS)
    fig, ax = plt.subplots(figsize=(1.3 * nx + 2.4, 0.9 * ny + 1.8))
    ax.pcolormesh(np.arange(nx + 1) - 0.5, np.arange(ny + 1) - 0.5, codes + 1, cmap=cmap, vmin=0,
                  vmax=len(STATES), edgecolors="white", linewidth=1.5)
    for j in range(ny):
        for i in range(nx):
            text = labels[j, i] if codes[j, i] >= 0 else (labels[j, i] or "no result")
            ax.text(i, j, text.replace("-", "-\n", 1) if len(text) > 10 else text, ha="center",
                    va="center", fontsize=7)
    xv = sweep[xd].values
    ax.set_xticks(range(nx), [f"{v:g}" if np.issubdtype(np.asarray(xv).dtype, np.number) else str(v) for v in xv])
    ax.set_xlabel(axis_label(xd))
    if yd is not None:
        yv = sweep[yd].values
        ax.set_yticks(range(ny), [f"{v:g}" if np.issubdtype(np.asarray(yv).dtype, np.number) else str(v) for v in yv])
        ax.set_ylabel(axis_label(yd))
    else:
        ax.set_yticks([])
    sub = ", ".join(_coord_label(d, sweep[d].values[0]) for d in other)
    ax.set_title((title or "vibration states") + (f" ({sub})" if sub else ""), fontsize=9)
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in STATE_COLOURS]
    ax.legend(handles, STATES, fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.tight_layout()
    save_figure(fig, path)
    return path


def sweep_share_figure(sweep: xr.Dataset, path, title: str = "") -> Path:
    """The energy distribution at every sweep point, stacked, with 95 % intervals (paper Fig. 6/7);
    a point without one (not steady, no input work, no result) is labelled so."""
    path = Path(path)
    share = sweep.share
    dims = [d for d in share.dims if d != "form"]
    stack = lambda v: v.stack(point=dims) if dims else v.expand_dims(point=[0])
    keep = [v for v in ("share", "share_half_width", "thermal_share", "share_reason", "status") if v in sweep]
    flat = stack(sweep[keep])
    n = flat.sizes["point"]
    fig, ax = plt.subplots(1, 1, figsize=(max(5.0, 0.55 * n + 2.5), 3.6))
    # ticks name the inner swept parameters; the outer one labels each group of bars
    tick_dims = dims[1:] if len(dims) > 1 else dims
    ticks = ["\n".join(_coord_label(d, flat.isel(point=k)[d].values) for d in tick_dims) for k in range(n)]
    inner = int(np.prod([share.sizes[d] for d in dims[1:]])) if len(dims) > 1 else n
    for k in range(n):
        pt = flat.isel(point=k)
        values, errors, thermal = _point(pt)
        if not any(np.isfinite(x) for x in values.values()):
            ok = "status" not in pt or str(pt.status.values) in ("ok", "")
            note = "not steady" if ok and "share_reason" in pt and "steady" in str(pt.share_reason.values) else (
                "no distribution" if ok else "no result")
            ax.text(k, 2.0, note, rotation=90, ha="center", va="bottom", fontsize=7)
        _share_bar(ax, k, values, errors, thermal, 0.7, legend=True)
    if len(dims) > 1:
        for b in range(inner, n, inner):
            ax.axvline(b - 0.5, color="black", lw=0.6)
        for g, b in enumerate(range(0, n, inner)):
            ax.text(b + (inner - 1) / 2, 1.01, _coord_label(dims[0], share[dims[0]].values[g]),
                    transform=ax.get_xaxis_transform(), ha="center", va="bottom", fontsize=8)
    ax.axhline(0.0, color="black", lw=0.6)
    ax.axhline(100.0, color="black", lw=0.6, ls=":")
    ax.set_ylabel("share of the energy supplied (%)")
    ax.grid(True, axis="y", alpha=0.3)
    _dedup_legend(ax)
    ax.set_xticks(range(n), ticks, fontsize=7)
    fig.suptitle(title or "energy distribution across the sweep", fontsize=10, y=1.0 if len(dims) > 1 else None)
    fig.tight_layout()
    save_figure(fig, path)
    return path
