"""Virtual thermometers: infrared maps, probes in the bed, a time-sampling recorder.

The paper (seed/paper.md, "Thermal energy consumption test") measures with an infrared
camera and two contact probes, one deep inside the bed and one at its bottom. Here:

* :func:`ir_image`: the container's outer side surface unrolled into an image of height ×
  angle, K. The model is axisymmetric, so every column is the same: the angle axis is
  there so the image has the shape (and the PNG the look) of an IR picture, and so a
  later 3-D model can fill it. Emissivity is not applied: the image shows true surface
  temperature (an IR camera set to the surface's emissivity shows the same).
* :func:`bed_top_image`: what the paper's camera saw with the lid opened: the top of the
  bed from above, each pixel the temperature of the highest particle under it.
* :class:`Probes`: the temperature at a point inside the bed, read as the mean of the k
  particles nearest to the point (a probe tip touches a few balls); :func:`bed_probes`
  places the paper's two (bed centre, and bed bottom on the axis).
* :class:`ThermalRecorder`: samples all of it, the energy budget and the powers at its own
  interval; :meth:`ThermalRecorder.to_dataset` returns an xarray Dataset with units.
* :func:`save_ir_png`: an image as a PNG (matplotlib's Agg canvas, no display needed).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import xarray as xr
from scipy.spatial import cKDTree

from .container import OUTER_FACES

__all__ = ["ir_image", "outer_side_profile", "bed_top_image", "save_ir_png", "Probes",
           "bed_probes", "ThermalRecorder", "stored_heat_from_thermometers"]


def outer_side_profile(container, temperature: np.ndarray, heights: np.ndarray) -> np.ndarray:
    """Outer side-wall surface temperature (K) at heights z (m, container coordinates)."""
    g = container.geometry
    z = np.asarray(heights, float)
    return container.temperature_at(temperature, np.full(z.size, g.outer_radius), z)


def ir_image(container, temperature: np.ndarray, n_height: int = 48,
             n_angle: int = 72) -> xr.DataArray:
    """Unrolled outer side surface, dims (height, angle), K (angle-independent, see above)."""
    g = container.geometry
    z = g.z_min + (np.arange(n_height) + 0.5) * g.outer_height / n_height
    angle = (np.arange(n_angle) + 0.5) * 360.0 / n_angle
    prof = outer_side_profile(container, temperature, z)
    img = np.repeat(prof[:, None], n_angle, axis=1)
    return xr.DataArray(
        img, dims=("height", "angle"),
        coords={"height": ("height", z, {"units": "m", "long_name": "height above the inner bottom face"}),
                "angle": ("angle", angle, {"units": "degree", "long_name": "azimuth"})},
        attrs={"units": "K", "long_name": "outer side-wall surface temperature (virtual IR)",
               "note": "axisymmetric model: values do not depend on angle", "outer_radius": g.outer_radius})


def bed_top_image(positions: np.ndarray, radius, temperature: np.ndarray,
                  pixel: float = 0.5e-3, extent: float | None = None) -> xr.DataArray:
    """Top view of the bed: temperature of the highest particle surface under each pixel
    (NaN where no particle), dims (y, x), K. ``positions`` (N, 3) m; ``radius`` m."""
    x = np.asarray(positions, float)
    rad = np.broadcast_to(np.asarray(radius, float), (x.shape[0],))
    half = extent if extent is not None else float(np.max(np.abs(x[:, :2]) + rad[:, None]))
    n = max(int(math.ceil(2.0 * half / pixel)), 1)
    c = -half + (np.arange(n) + 0.5) * (2.0 * half / n)
    px, py = np.meshgrid(c, c)
    pix = np.column_stack([px.ravel(), py.ravel()])
    d = cKDTree(pix).sparse_distance_matrix(cKDTree(x[:, :2]), float(rad.max()),
                                            output_type="ndarray")     # keeps zero distances
    inside = d["v"] < rad[d["j"]]
    pi, pj, dist = d["i"][inside], d["j"][inside], d["v"][inside]
    top = x[pj, 2] + np.sqrt(np.maximum(rad[pj] ** 2 - dist**2, 0.0))
    img = np.full(pix.shape[0], np.nan)
    if pi.size:
        order = np.lexsort((top, pi))
        last = np.r_[pi[order][1:] != pi[order][:-1], True]
        sel = order[last]
        img[pi[sel]] = np.asarray(temperature, float)[pj[sel]]
    return xr.DataArray(img.reshape(n, n), dims=("y", "x"),
                        coords={"y": ("y", c, {"units": "m"}), "x": ("x", c, {"units": "m"})},
                        attrs={"units": "K", "long_name": "bed top surface temperature (virtual IR, lid open)"})


def save_ir_png(image: xr.DataArray, path, title: str | None = None,
                vmin: float | None = None, vmax: float | None = None) -> Path:
    """Write a 2-D temperature image as a PNG with a colour bar (°C); returns the path."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=(6.0, 4.0), dpi=120)
    FigureCanvasAgg(fig)
    dim_y, dim_x = image.dims
    xs, ys = image[dim_x].values, image[dim_y].values
    data = image.values - 273.15
    lim = dict(vmin=None if vmin is None else vmin - 273.15, vmax=None if vmax is None else vmax - 273.15)
    if dim_x == "angle" and "outer_radius" in image.attrs:
        # an axisymmetric wall seen by a camera: the front half of the cylinder projected onto
        # the image plane (x = R sin θ), beside the temperature against height that it shows
        fig.set_size_inches(7.5, 4.0)
        ax, side = fig.subplots(1, 2, gridspec_kw={"width_ratios": [3, 2]})
        r = float(image.attrs["outer_radius"])
        theta = (np.arange(96) + 0.5) / 96 * math.pi - 0.5 * math.pi
        prof = data.mean(axis=1)
        mesh = ax.pcolormesh(r * np.sin(theta) * 1e3, ys * 1e3, np.repeat(prof[:, None], theta.size, axis=1),
                             shading="nearest", cmap="inferno", **lim)
        ax.set_aspect("equal")
        ax.set_xlabel("projected width, camera view (mm)")
        ax.set_ylabel(f"{dim_y} (mm)")
        side.plot(prof, ys * 1e3, color="k", lw=1.2)
        side.set_xlabel("temperature (°C)")
        side.set_ylim(ax.get_ylim())
        side.grid(True, alpha=0.3)
        side.set_title("profile (axisymmetric model:\nthe same at every angle)", fontsize=8)
    else:
        ax = fig.add_subplot(1, 1, 1)
        mesh = ax.pcolormesh(xs * (1.0 if dim_x == "angle" else 1e3), ys * 1e3, data, shading="nearest",
                             cmap="inferno", **lim)
        ax.set_xlabel("angle (degree)" if dim_x == "angle" else f"{dim_x} (mm)")
        ax.set_ylabel(f"{dim_y} (mm)")
        if dim_x != "angle":
            ax.set_aspect("equal")
    fig.colorbar(mesh, ax=ax, label="temperature (°C)")
    ax.set_title(title or image.attrs.get("long_name", ""), fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    return path


class Probes:
    """Point thermometers in the bed: each reads the mean temperature of the ``k``
    particles nearest to its point. ``positions`` (N, 3), ``points`` (P, 3), m."""

    def __init__(self, positions: np.ndarray, points: np.ndarray, names=None, k: int = 4):
        pos = np.asarray(positions, float)
        pts = np.atleast_2d(np.asarray(points, float))
        k = int(min(max(k, 1), pos.shape[0]))
        _, idx = cKDTree(pos).query(pts, k)
        self.index = np.asarray(idx).reshape(pts.shape[0], k)
        self.points = pts
        self.names = list(names) if names is not None else [f"probe_{i}" for i in range(len(pts))]
        if len(self.names) != pts.shape[0]:
            raise ValueError(f"Probes: {len(self.names)} names for {pts.shape[0]} points")

    def read(self, particle_temperature: np.ndarray) -> np.ndarray:
        """Probe readings, K."""
        return np.asarray(particle_temperature, float)[self.index].mean(axis=1)


def bed_probes(positions: np.ndarray, radius: float, k: int = 4) -> Probes:
    """The paper's two probes: ``inside`` at the bed's centre (axis, half the bed height),
    ``bottom`` on the axis one particle radius above the bottom layer."""
    pos = np.asarray(positions, float)
    z0, z1 = pos[:, 2].min(), pos[:, 2].max()
    pts = np.array([[0.0, 0.0, 0.5 * (z0 + z1)], [0.0, 0.0, z0 + radius]])
    return Probes(pos, pts, names=["inside", "bottom"], k=k)


def stored_heat_from_thermometers(heat_capacity: float, start, end) -> float:
    """The paper's Q_H: total heat capacity (J/K) × the mean rise of the thermometer
    readings (K) between two samples, J."""
    return float(heat_capacity) * float(np.mean(np.asarray(end, float) - np.asarray(start, float)))


class ThermalRecorder:
    """Samples a :class:`thermal.solver.ThermalSolver` every ``every`` seconds.

    Records particle statistics, the probes (if given), the container's mean, outer-face and
    outer-side means and IR image (if there is a container; the image only with ``ir``), the
    energy budget and powers; with ``container_field`` also the container's whole field at
    every sample (row key ``container``, K at the FEM dofs: 8 bytes a dof a sample); particle
    and container fields every ``snapshot_every`` seconds (None: never). ``particles``: the network node of each particle (default: every
    node is a particle, in order), so that extra nodes (``air_node``, recorded as ``air``)
    stay out of the particle statistics. Temperatures are formed as T∞ + excess, so a field
    still at the room temperature reads exactly T∞."""

    def __init__(self, every: float, probes: Probes | None = None, ir: bool = True,
                 n_height: int = 48, n_angle: int = 72, snapshot_every: float | None = None,
                 particles: np.ndarray | None = None, air_node: int | None = None,
                 container_field: bool = False):
        if not every > 0.0:
            raise ValueError(f"every = {every}: must be > 0 s")
        self.every = float(every)
        self.snapshot_every = snapshot_every
        self.probes = probes
        self.ir = ir
        self.n_height, self.n_angle = n_height, n_angle
        self.particles = None if particles is None else np.asarray(particles, np.int64)
        self.air_node = air_node
        self.container_field = bool(container_field)
        self._next = 0.0
        self._next_snap = 0.0
        self.rows: list[dict] = []
        self.images: list[xr.DataArray] = []
        self.snapshots: list[tuple[float, np.ndarray, np.ndarray]] = []
        self._solver = None
        self._rows_of = None          # container's row sums, built at the first sample

    def __call__(self, solver, force: bool = False) -> None:
        """Sample if the clock says so (or ``force``: e.g. at the end of a run; a second
        sample at the same time is skipped)."""
        self._solver = solver
        t = solver.time
        tol = 1e-9 * self.every
        if (force or t + tol >= self._next) and not (
                self.rows and abs(self.rows[-1]["time"] - t) <= tol):
            self._sample(solver)
            self._next = (math.floor((t + tol) / self.every) + 1) * self.every
        if self.snapshot_every and t + tol >= self._next_snap:
            self.snapshots.append((t, solver.particle_temperature.copy(),
                                   solver.container_temperature.copy()))
            self._next_snap = (math.floor((t + tol) / self.snapshot_every) + 1) * self.snapshot_every

    def _container_rows(self, c):
        if self._rows_of is None:
            outer = [f for f in OUTER_FACES if f in c.facet_basis]
            outer_row = sum(np.asarray(c.face_mass(f).sum(axis=0)).ravel() for f in outer)
            side_row = np.asarray(c.face_mass("outer_side").sum(axis=0)).ravel()
            cap_row = np.asarray(c.mass.sum(axis=0)).ravel()
            self._rows_of = (cap_row, float(cap_row.sum()), outer_row, float(outer_row.sum()),
                             side_row, float(side_row.sum()))
        return self._rows_of

    def _sample(self, s) -> None:
        t_inf = s.ambient_temperature
        th = s.theta
        tp = th[: s.n_particles] if self.particles is None else th[self.particles]
        row = {"time": s.time, "tp_mean": t_inf + float(tp.mean()),
               "tp_max": t_inf + float(tp.max()), "tp_min": t_inf + float(tp.min()),
               **{f"q_{k}": v for k, v in s.budget.as_dict().items()},
               **{f"p_{k}": v for k, v in s.power.items()}}
        if self.probes is not None:
            row["probes"] = t_inf + self.probes.read(tp)
        if self.air_node is not None:
            row["air"] = t_inf + float(th[self.air_node])
        if s.container is not None:
            tc = th[s.n_particles:]
            cap, cap_sum, outer, outer_area, side, side_area = self._container_rows(s.container)
            row["tc_mean"] = t_inf + float(cap @ tc) / cap_sum
            row["outer_mean"] = t_inf + float(outer @ tc) / outer_area
            row["side_mean"] = t_inf + float(side @ tc) / side_area
            if self.container_field:
                row["container"] = t_inf + tc
            if self.ir:
                self.images.append(ir_image(s.container, s.container_temperature,
                                            self.n_height, self.n_angle))
        self.rows.append(row)

    def to_dataset(self) -> xr.Dataset:
        """All samples as a Dataset (time in s, temperatures in K, heat in J, power in W)."""
        t = np.array([r["time"] for r in self.rows])
        tc = {"time": ("time", t, {"units": "s", "long_name": "time since the heat model start"})}
        ds = xr.Dataset(coords=tc)

        def add(name, key, units, long_name):
            ds[name] = ("time", np.array([r[key] for r in self.rows]),
                        {"units": units, "long_name": long_name})

        add("particle_temperature_mean", "tp_mean", "K", "mean particle temperature")
        add("particle_temperature_max", "tp_max", "K", "highest particle temperature")
        add("particle_temperature_min", "tp_min", "K", "lowest particle temperature")
        for key, long_name in (("source", "heat put in by the sources"),
                               ("stored", "heat stored (particles + container)"),
                               ("stored_particles", "heat stored in the particles"),
                               ("stored_container", "heat stored in the container"),
                               ("convected", "heat convected to the room"),
                               ("radiated", "heat radiated to the room"),
                               ("ambient", "heat to ambient through particle-air links"),
                               ("residual", "energy budget residual (source - lost - stored)")):
            add(f"heat_{key}", f"q_{key}", "J", long_name)
        for key, long_name in (("source", "source power"), ("convected", "convected power"),
                               ("radiated", "radiated power"), ("ambient", "power to ambient air"),
                               ("bed_to_wall", "power from the bed into the container")):
            add(f"power_{key}", f"p_{key}", "W", long_name)
        if self.probes is not None:
            ds = ds.assign_coords(probe=("probe", self.probes.names))
            ds["probe_temperature"] = (("time", "probe"), np.array([r["probes"] for r in self.rows]),
                                       {"units": "K", "long_name": "probe temperature (mean of nearest particles)"})
        if self.rows and "tc_mean" in self.rows[0]:
            add("container_temperature_mean", "tc_mean", "K", "heat-capacity weighted mean container temperature")
            add("outer_surface_temperature_mean", "outer_mean", "K",
                "area-weighted mean temperature of the container's outer faces")
            add("ir_surface_temperature_mean", "side_mean", "K",
                "area-weighted mean temperature of the outer side wall (IR camera field)")
        if self.air_node is not None:
            add("air_temperature", "air", "K", "temperature of the air node")
        if self.images:
            img = xr.concat(self.images, dim="time").assign_coords(time=t)
            ds["ir_outer_side"] = img
        if self.snapshots:
            ts = np.array([s[0] for s in self.snapshots])
            ds = ds.assign_coords(snapshot_time=("snapshot_time", ts, {"units": "s"}))
            ds["particle_temperature"] = (("snapshot_time", "particle"),
                                          np.array([s[1] for s in self.snapshots]),
                                          {"units": "K", "long_name": "particle temperature"})
            if self._solver is not None and self._solver.container is not None:
                loc = self._solver.container.doflocs
                ds = ds.assign_coords(r=("dof", loc[0], {"units": "m"}),
                                      z=("dof", loc[1], {"units": "m"}))
                ds["container_temperature"] = (("snapshot_time", "dof"),
                                               np.array([s[2] for s in self.snapshots]),
                                               {"units": "K", "long_name": "container temperature at the FEM nodes"})
        return ds
