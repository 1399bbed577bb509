"""The virtual twin of the paper's side-view high-speed camera (10 000 frames/s).

Renders frames.nc (``coupling.record.frames``) as the camera saw the bed through the transparent
PMMA wall: an orthographic view along +y onto the x-z plane, every sphere a disc of its
true radius in data units, drawn far to near (painter's order by depth y, the camera at
y = -inf), so the balls against the front wall hide those behind them as in the film.
Colour: each particle's translational kinetic energy, on a logarithmic scale (energies in a
vibrated bed span decades between the bottom layer and the flying top) shared by all
frames, so that colours compare across the period. The container is outlined: inner
cavity in black, the wall section in grey.

By default the view is the lab frame (a camera on a tripod): the cup and the bed move by
the drive displacement z_c. ``lab_frame=False`` follows the container.

All discs of one frame are one :class:`~matplotlib.collections.EllipseCollection` in data
units: a frame of 17 000 particles is one draw call, not 17 000 patches.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
from matplotlib.animation import PillowWriter  # noqa: E402
from matplotlib.collections import EllipseCollection  # noqa: E402
from matplotlib.colors import LogNorm  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from coupling.output.files import atomic_write  # noqa: E402
from coupling.output.cf import number  # noqa: E402

CMAP = "viridis"
STRIP_FRAMES = 8


def energy_norm(ke: np.ndarray) -> LogNorm:
    """Log colour scale for kinetic energies (J) shared by all frames.

    Top: the largest energy. Bottom: the 1st percentile of the positive energies, but no more
    than six decades below the top, so that a few particles at rest (exact zeros, or 1e-30 J)
    do not squeeze the range where the bed's motion is."""
    e = np.asarray(ke, float)
    pos = e[np.isfinite(e) & (e > 0)]
    if pos.size == 0:
        return LogNorm(vmin=1e-12, vmax=1e-11, clip=True)
    top = float(pos.max())
    low = max(float(np.percentile(pos, 1.0)), top * 1e-6)
    if not low < top:
        low = top / 10.0
    return LogNorm(vmin=low, vmax=top, clip=True)


class SideView:
    """A figure with one frame of the bed; :meth:`draw` shows frame ``k``.

    ``ax`` (optional): draw into an existing Axes (the strip) instead of a new figure;
    ``colorbar``: add the kinetic-energy colour bar."""

    def __init__(self, frames: xr.Dataset, *, lab_frame: bool = True, norm: LogNorm | None = None,
                 ax=None, colorbar: bool = True, title: str = "", figsize=(6.4, 4.6), dpi: int = 100,
                 label: bool = True):
        self.ds = frames
        self.lab = bool(lab_frame)
        self.x = frames.position.values
        self.ke = frames.kinetic_energy.values
        self.rad = frames.radius.values.astype(float)
        self.zc = frames.container_z.values if self.lab else np.zeros(frames.sizes["frame"])
        self.norm = norm if norm is not None else energy_norm(self.ke)
        self.cmap = plt.get_cmap(CMAP)
        a = lambda name, default: number(frames, name, default)
        self.R = float(a("container_inner_radius", np.nanmax(np.hypot(self.x[..., 0], self.x[..., 1]))
                         + self.rad.max()))
        self.H = float(a("container_inner_height", np.nanmax(self.x[..., 2]) + self.rad.max()))
        self.t = float(a("container_wall_thickness", 0.0))
        self.lid = bool(a("container_lid", 1))
        if ax is None:
            self.fig, self.ax = plt.subplots(figsize=figsize, dpi=dpi)
        else:
            self.fig, self.ax = ax.figure, ax
        ax = self.ax
        ax.set_aspect("equal")
        pad = 0.04 * (self.R + self.t)
        exc = float(np.max(np.abs(self.zc))) if self.zc.size else 0.0
        top = self.H + (self.t if self.lid else 0.0)
        ax.set_xlim(-(self.R + self.t + pad) * 1e3, (self.R + self.t + pad) * 1e3)
        ax.set_ylim((-self.t - exc - pad) * 1e3, (top + exc + pad) * 1e3)
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("z (mm, lab)" if self.lab else "z (mm, above the container bottom)")
        if title:
            ax.set_title(title, fontsize=9)
        (self.inner,) = ax.plot([], [], color="black", lw=1.0, zorder=3)
        (self.outer,) = ax.plot([], [], color="0.55", lw=1.0, zorder=3)
        self.coll = None
        self.text = ax.text(0.02, 0.98, "", transform=ax.transAxes, va="top", ha="left", fontsize=8, zorder=4,
                            bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.85, "pad": 1.5}) \
            if label else None
        if colorbar:
            sm = plt.cm.ScalarMappable(norm=self.norm, cmap=self.cmap)
            self.fig.colorbar(sm, ax=ax, label="translational kinetic energy (J)", shrink=0.9)

    def _outline(self, dz: float):
        R, H, t = self.R * 1e3, self.H * 1e3, self.t * 1e3
        z0 = dz * 1e3
        self.inner.set_data([-R, -R, R, R] + ([-R] if self.lid else []),
                            [z0 + H, z0, z0, z0 + H] + ([z0 + H] if self.lid else []))
        if t > 0:
            top = H + (t if self.lid else 0.0)
            self.outer.set_data([-R - t, -R - t, R + t, R + t] + ([-R - t] if self.lid else []),
                                [z0 + top, z0 - t, z0 - t, z0 + top] + ([z0 + top] if self.lid else []))

    def draw(self, k: int):
        """Show frame k; returns the artists that changed."""
        x = self.x[k]
        order = np.argsort(-x[:, 1], kind="stable")       # far (large y) first
        dz = float(self.zc[k])
        xy = np.column_stack([x[order, 0], x[order, 2] + dz]) * 1e3
        d = 2.0 * self.rad[order] * 1e3
        ke = np.maximum(np.nan_to_num(self.ke[k][order], nan=0.0), self.norm.vmin)
        if self.coll is None:
            self.coll = EllipseCollection(d, d, np.zeros_like(d), units="xy", offsets=xy,
                                          offset_transform=self.ax.transData, cmap=self.cmap,
                                          norm=self.norm, edgecolors="none", zorder=2)
            self.ax.add_collection(self.coll)
        else:
            self.coll.set_offsets(xy)
            self.coll.set_widths(d)
            self.coll.set_heights(d)
        self.coll.set_array(ke)
        self._outline(dz)
        artists = [self.coll, self.inner, self.outer]
        if self.text is not None:
            ph = float(self.ds.phase.values[k])
            t_ms = (float(self.ds.time.values[k]) - float(number(self.ds, "t_start", self.ds.time.values[0]))) * 1e3
            self.text.set_text(f"t = {ph:.3f} T  ({t_ms:.2f} ms)")
            artists.append(self.text)
        return artists


def frame_rate(frames: xr.Dataset) -> float:
    """Frames per second of the virtual camera (from the frame times)."""
    t = frames.time.values
    return float(1.0 / np.median(np.diff(t))) if t.size > 1 else float("nan")


def camera_gif(frames: xr.Dataset, path, *, fps: float = 20.0, lab_frame: bool = True,
               title: str = "", dpi: int = 100) -> Path:
    """An animated GIF of all frames (one drive period, looping)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rate = frame_rate(frames)
    head = f"virtual side camera, {rate:.0f} frames/s" if np.isfinite(rate) else "virtual side camera"
    view = SideView(frames, lab_frame=lab_frame, title=f"{title}\n{head}" if title else head, dpi=dpi)
    writer = PillowWriter(fps=fps)

    def grab(tmp):
        # frames are grabbed by hand rather than through FuncAnimation.save, which draws each
        # frame twice (once to advance, once to grab): at 17 000 discs a draw is most of the cost
        with writer.saving(view.fig, tmp, dpi):
            for k in range(frames.sizes["frame"]):
                view.draw(k)
                writer.grab_frame()
    try:
        atomic_write(path, grab)
    finally:
        plt.close(view.fig)
    return path


def strip_indices(n_frames: int, count: int = STRIP_FRAMES) -> np.ndarray:
    """About ``count`` frame indices evenly spread over the period."""
    if n_frames <= count:
        return np.arange(n_frames)
    return np.unique(np.round(np.arange(count) * n_frames / count).astype(int))


def camera_strip(frames: xr.Dataset, path, *, count: int = STRIP_FRAMES, lab_frame: bool = True,
                 title: str = "", dpi: int = 120) -> Path:
    """A PNG of ``count`` frames across the period, one colour scale."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    idx = strip_indices(frames.sizes["frame"], count)
    cols = min(4, max(len(idx), 1))
    rows = int(np.ceil(len(idx) / cols)) if len(idx) else 1
    fig, axes = plt.subplots(rows, cols, figsize=(3.0 * cols + 1.0, 2.4 * rows + 0.6), dpi=dpi,
                             squeeze=False, layout="constrained")
    norm = energy_norm(frames.kinetic_energy.values)
    for ax in axes.ravel()[len(idx):]:
        ax.set_visible(False)
    for ax, k in zip(axes.ravel(), idx):
        view = SideView(frames, lab_frame=lab_frame, norm=norm, ax=ax, colorbar=False, label=False)
        view.draw(int(k))
        ax.set_title(f"t = {float(frames.phase.values[k]):.3f} T", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.xaxis.label.set_size(7)
        ax.yaxis.label.set_size(7)
    sm = plt.cm.ScalarMappable(norm=norm, cmap=plt.get_cmap(CMAP))
    fig.colorbar(sm, ax=axes.ravel().tolist(), label="translational kinetic energy (J)", shrink=0.8)
    if title:
        fig.suptitle(title, fontsize=9)
    try:
        atomic_write(path, lambda tmp: fig.savefig(tmp, format="png"))
    finally:
        plt.close(fig)
    return path
