"""ParaView snapshots (``*.vtu``, via meshio) of the bed and of the container.

Both files share the container frame: axis at x = y = 0, inner face of the bottom at z = 0,
metres, so they overlay in ParaView without a transform.

* ``particles.vtu`` (:func:`write_particles_vtu`): one VTK vertex cell per particle at a
  frame of frames.nc (the pipeline writes the last one), point data ``id`` (the particle
  index of every other output), ``radius`` (m), ``velocity`` (m/s, lab frame), ``speed``
  (m/s), ``kinetic_energy`` (J, translational, lab frame), ``spin`` (rad/s),
  ``wall_contact_force`` (N, the walls' force on the particle), ``particle_contact_force``
  (N, the net force of the other particles on it; ParaView colours a vector by its
  magnitude) and, when the heat stage ran, ``temperature`` (K).
* ``particles.pvd`` (:func:`write_particles_series`): every frame of frames.nc (one drive
  period) as ``particles/particles_NNNN.vtu`` with the same point data but the temperature,
  in a ParaView collection whose time values are the frames' times (s): open the ``.pvd``
  and press play. Show them with ParaView's
  "Point Gaussian" representation scaled by ``radius`` (or a Glyph filter, sphere, scale by
  ``radius`` times 2). The temperature is the heat run's final particle temperature, hours
  of shaking after the DEM window: it is painted on the frame's positions, which the heat
  stage takes as representative of the bed (it averages positions over the window).
* ``container.vtu`` (:func:`write_container_vtu`): the cup's final temperature field
  (K). thermal.nc stores the axisymmetric finite-element solution as values at the
  biquadratic (Q2) nodes with their (r, z); the mesh was a tensor grid minus the cavity,
  so the Q2 nodes themselves form a tensor grid, with the cavity's interior nodes missing.
  That grid is rebuilt from (r, z) alone (a cell is solid when all four corners are
  nodes: every cavity cell has a corner strictly inside the cavity, since the cavity is at
  least one element across) and revolved about the axis into hexahedra, and into wedges
  for the cells on the axis. Point values are the nodal temperatures, so ParaView's
  trilinear interpolation between them is a linear reading of the Q2 field on a grid of
  half the element size. The model is axisymmetric: the field does not depend on the
  angle (the ring average of the contacts' heat, thermal/container.py).
* ``container.pvd`` (:func:`write_container_series`): the cup's field over the heat run,
  thermal.nc's ``container_temperature`` (every 60 s by default, the first at the start, all
  at ambient; the last is container.vtu's field) at up to SERIES_TIMES of its times, evenly
  spread with the first and the last (every 5 min of the default 2 h), as
  ``container/container_NNNN.vtu`` on the one revolved mesh of container.vtu, in a
  collection whose time values are those times (s). Each file carries the whole mesh
  again (a .pvd cannot share it): for the paper's cup (861 dofs, 40 670 points) 0.75 MB a
  time: 25 times 18.8 MB in 0.6 CPU-s, all 121 times 91 MB in 4.3 s (this 2-core machine, zlib
  level 1); thermal.nc holds every time. The
  heat run's hours and the DEM window's milliseconds are separate clocks: open the two
  series in separate ParaView windows (or views with their own time), not in one animation.
"""

from __future__ import annotations

import math
from pathlib import Path
import threading
import zlib

import meshio
import numpy as np
import xarray as xr

from coupling.output.cf import number
from coupling.output.files import atomic_write

SECTORS = 48
SERIES_TIMES = 25  # container.pvd: every file repeats the mesh (0.75 MB for the paper's cup)


# zlib level of the VTU data blocks. meshio compresses at zlib's default (6) and takes no
# level; its writer looks the compressor up as the module global ``zlib`` of meshio.vtu._vtu,
# which _write swaps for one at this level while it writes. Any level decompresses to the same
# bytes; level 1 is faster than 6 (docs/performance.md) for files a little larger.
ZLIB_LEVEL = 1
_swap = threading.Lock()


class _Zlib:
    """zlib at a fixed compression level, for meshio's VTU writer."""

    def __init__(self, level: int):
        self.level = level

    def compress(self, data):
        return zlib.compress(data, self.level)

    def __getattr__(self, name):  # everything else (decompress, ...) as zlib has it
        return getattr(zlib, name)


def _write(mesh: meshio.Mesh, path, level: int | None = None) -> Path:
    path = Path(path)
    from meshio.vtu import _vtu

    with _swap:
        saved = _vtu.zlib
        _vtu.zlib = _Zlib(ZLIB_LEVEL if level is None else level)
        try:
            atomic_write(path, lambda tmp: meshio.write(tmp, mesh, file_format="vtu"))
        finally:
            _vtu.zlib = saved
    return path


def particles_mesh(positions, radius, *, velocity=None, kinetic_energy=None, speed=None,
                   temperature=None, spin=None, wall_contact_force=None,
                   particle_contact_force=None) -> meshio.Mesh:
    """Particles as vertex cells with their per-particle data as point data (SI units)."""
    x = np.asarray(positions, dtype=np.float64)
    n = x.shape[0]
    data = {"id": np.arange(n, dtype=np.int64),
            "radius": np.broadcast_to(np.asarray(radius, np.float64), (n,)).copy()}
    for name, val in (("velocity", velocity), ("speed", speed), ("kinetic_energy", kinetic_energy),
                      ("spin", spin), ("wall_contact_force", wall_contact_force),
                      ("particle_contact_force", particle_contact_force), ("temperature", temperature)):
        if val is not None:
            arr = np.asarray(val, dtype=np.float64)
            if arr.shape[0] != n:
                raise ValueError(f"particles_mesh: {name} has {arr.shape[0]} rows for {n} particles")
            data[name] = arr
    return meshio.Mesh(x, [("vertex", np.arange(n, dtype=np.int64)[:, None])], point_data=data)


def particle_temperature(thermal: xr.Dataset | None, n: int):
    """Per-particle final temperature (K) from thermal.nc, or None if it holds none for n particles."""
    if thermal is None or "particle_temperature_final" not in thermal:
        return None
    t = thermal["particle_temperature_final"].values
    return t if t.shape == (n,) else None


def _frame_mesh(frames: xr.Dataset, frame: int, temperature=None) -> meshio.Mesh:
    f = frames.isel(frame=frame)
    optional = {name: f[name].values for name in ("spin", "wall_contact_force", "particle_contact_force")
                if name in f}
    return particles_mesh(f.position.values, frames.radius.values, velocity=f.velocity.values,
                          speed=f.speed.values, kinetic_energy=f.kinetic_energy.values,
                          temperature=temperature, **optional)


def write_particles_vtu(frames: xr.Dataset, path, *, frame: int = -1,
                        thermal: xr.Dataset | None = None) -> Path:
    """particles.vtu from one frame of frames.nc (default the last)."""
    return _write(_frame_mesh(frames, frame, particle_temperature(thermal, frames.sizes["particle"])), path)


def _write_collection(path: Path, datasets) -> Path:
    """A ParaView collection (.pvd) of (time in s, file relative to it)."""
    from xml.sax.saxutils import quoteattr

    rows = [f'    <DataSet timestep="{float(t)!r}" group="" part="0" file={quoteattr(name)}/>'
            for t, name in datasets]
    text = ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
            "  <Collection>\n" + "\n".join(rows) + "\n  </Collection>\n</VTKFile>\n")
    atomic_write(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))
    return path


def _write_series(path, times, mesh_at) -> Path:
    """``path`` (a .pvd collection) and ``mesh_at(k)`` for each of ``times`` as a .vtu in the
    folder beside it named after it (particles.pvd -> particles/particles_NNNN.vtu); the
    collection is written last, so it never names a file that is not there."""
    path = Path(path)
    folder = path.with_suffix("")
    folder.mkdir(parents=True, exist_ok=True)
    datasets = []
    for k, t in enumerate(times):
        name = f"{folder.name}_{k:04d}.vtu"
        _write(mesh_at(k), folder / name)
        datasets.append((t, f"{folder.name}/{name}"))
    return _write_collection(path, datasets)


def write_particles_series(frames: xr.Dataset, path) -> Path:
    """particles.pvd and particles/particles_NNNN.vtu: every frame of frames.nc, at the frames' times."""
    return _write_series(path, frames.time.values, lambda k: _frame_mesh(frames, k))


def _grid_index(values: np.ndarray, tol: float):
    """Grid lines of scattered coordinates (merged within tol) and each value's line index."""
    order = np.argsort(values, kind="stable")
    v = values[order]
    new_line = np.r_[True, np.diff(v) > tol]
    line_of_sorted = np.cumsum(new_line) - 1
    idx = np.empty(values.size, np.int64)
    idx[order] = line_of_sorted
    lines = v[new_line]
    return lines, idx


def rz_cells(r, z) -> np.ndarray:
    """Solid quadrilaterals (M, 4) of node indices, counter-clockwise in (r, z), of the
    tensor grid that the nodes (r, z) lie on (module docstring)."""
    r = np.asarray(r, float)
    z = np.asarray(z, float)
    tol = 1e-9 * max(float(np.ptp(r)), float(np.ptp(z)), 1e-300)
    r_lines, ir = _grid_index(r, tol)
    z_lines, iz = _grid_index(z, tol)
    node = np.full((r_lines.size, z_lines.size), -1, np.int64)
    node[ir, iz] = np.arange(r.size)
    a, b = node[:-1, :-1], node[1:, :-1]
    c, d = node[1:, 1:], node[:-1, 1:]
    solid = (a >= 0) & (b >= 0) & (c >= 0) & (d >= 0)
    return np.stack([a[solid], b[solid], c[solid], d[solid]], axis=1)


def revolve(r, z, quads: np.ndarray, sectors: int = SECTORS):
    """Revolve an r-z quad mesh about the z axis.

    Returns (points (P, 3), cells [(type, conn)], node_of_point (P,)): hexahedra, and wedges
    for quads with an edge on the axis (their two axis nodes are one point each, not a
    ring). Orientation follows VTK: a hexahedron's first face has its right-hand normal
    towards the second; a wedge's first triangle has it away from the second."""
    r = np.asarray(r, float)
    z = np.asarray(z, float)
    s = int(sectors)
    if s < 3:
        raise ValueError(f"sectors = {sectors}: must be >= 3")
    tol = 1e-9 * max(float(np.ptp(r)), float(np.ptp(z)), 1e-300)
    on_axis = r <= tol
    n_axis = int(on_axis.sum())
    axis_id = np.full(r.size, -1, np.int64)
    axis_id[on_axis] = np.arange(n_axis)
    ring_id = np.full(r.size, -1, np.int64)
    ring_id[~on_axis] = np.arange(int((~on_axis).sum()))
    theta = 2.0 * math.pi * np.arange(s) / s

    # point id of node i at sector k: one shared point on the axis, a ring of s elsewhere
    def pid(i, k):
        return np.where(on_axis[i], axis_id[i], n_axis + ring_id[i] * s + k % s)

    ax_nodes = np.flatnonzero(on_axis)
    rg_nodes = np.flatnonzero(~on_axis)
    pts_axis = np.column_stack([np.zeros(n_axis), np.zeros(n_axis), z[ax_nodes]])
    rr = np.repeat(r[rg_nodes], s)
    th = np.tile(theta, rg_nodes.size)
    pts_ring = np.column_stack([rr * np.cos(th), rr * np.sin(th), np.repeat(z[rg_nodes], s)])
    points = np.vstack([pts_axis, pts_ring])
    node_of_point = np.concatenate([ax_nodes, np.repeat(rg_nodes, s)])

    q = np.asarray(quads, np.int64)
    # quads come counter-clockwise in (r, z): a=(r0,z0), b=(r1,z0), c=(r1,z1), d=(r0,z1)
    a, b, c, d = q.T
    axis_quad = on_axis[a] & on_axis[d]
    k = np.arange(s)
    hq = q[~axis_quad]
    ha, hb, hc, hd = (hq[:, j][:, None] for j in range(4))
    # a -> d -> c -> b runs clockwise in (r, z), so its normal is +theta, towards sector k+1
    hexes = np.stack([pid(ha, k), pid(hd, k), pid(hc, k), pid(hb, k),
                      pid(ha, k + 1), pid(hd, k + 1), pid(hc, k + 1), pid(hb, k + 1)],
                     axis=-1).reshape(-1, 8)
    wq = q[axis_quad]
    wa, wb, wc, wd = (wq[:, j][:, None] for j in range(4))
    zeros = np.zeros_like(k)
    # bottom triangle (z0) axis -> b(k+1) -> b(k) turns clockwise seen from +z: normal -z, away
    # from the top triangle (z1 > z0)
    wedges = np.stack([pid(wa, zeros), pid(wb, k + 1), pid(wb, k),
                       pid(wd, zeros), pid(wc, k + 1), pid(wc, k)], axis=-1).reshape(-1, 6)
    cells = []
    if hexes.size:
        cells.append(("hexahedron", hexes))
    if wedges.size:
        cells.append(("wedge", wedges))
    return points, cells, node_of_point


class _Cup:
    """The revolved container mesh of thermal.nc (points, cells, the dof of each point), built
    once and painted with any field on the dofs."""

    def __init__(self, thermal: xr.Dataset, sectors: int = SECTORS):
        r = thermal["r"].values
        z = thermal["z"].values
        self.points, self.cells, self.node = revolve(r, z, rz_cells(r, z), sectors)
        self.t_inf = number(thermal, "ambient_temperature", None)

    def mesh(self, temp) -> meshio.Mesh:
        temp = np.asarray(temp, np.float64)
        point_data = {"temperature": temp[self.node]}
        if self.t_inf is not None:
            point_data["temperature_rise"] = temp[self.node] - float(self.t_inf)
        return meshio.Mesh(self.points, self.cells, point_data=point_data)


def container_mesh(thermal: xr.Dataset, sectors: int = SECTORS) -> meshio.Mesh:
    """The cup's final temperature field from thermal.nc as a revolved volume mesh."""
    return _Cup(thermal, sectors).mesh(thermal["container_temperature_final"].values)


def has_container_field(thermal: xr.Dataset | None) -> bool:
    return (thermal is not None and "container_temperature_final" in thermal
            and "r" in thermal.coords and "z" in thermal.coords)


def has_container_series(thermal: xr.Dataset | None) -> bool:
    return has_container_field(thermal) and "container_temperature" in thermal


def write_container_vtu(thermal: xr.Dataset, path, sectors: int = SECTORS) -> Path:
    """container.vtu: the final container temperature (K) and its rise over ambient (K)."""
    return _write(container_mesh(thermal, sectors), path)


def series_times(count: int, most: int = SERIES_TIMES) -> np.ndarray:
    """Indices of the stored times that container.pvd keeps: all of them up to ``most``, else
    ``most`` evenly spread, the first and the last among them."""
    return np.unique(np.round(np.linspace(0, count - 1, min(count, most))).astype(np.int64))


def write_container_series(thermal: xr.Dataset, path, sectors: int = SECTORS) -> Path:
    """container.pvd and container/container_NNNN.vtu: thermal.nc's ``container_temperature``
    at :func:`series_times` of its times (s), on one revolved mesh."""
    cup = _Cup(thermal, sectors)
    field = thermal["container_temperature"].transpose("time", "dof").values
    keep = series_times(field.shape[0])
    return _write_series(path, thermal["time"].values[keep], lambda k: cup.mesh(field[keep[k]]))
