"""Frames of one drive period: what the paper's high-speed camera films, as data.

:class:`FrameRecorder` is a sample callback of the analysis window (``coupling.stages.dem``).
It keeps about ``frames_per_period`` samples of the first drive period of the window:
particle positions in the container frame (axis at x = y = 0, inner bottom at z = 0), lab-frame
velocities, speeds and translational kinetic energies, spins, and two contact forces on each
particle: the walls' (``wall_contact_force``) and the other particles' (``particle_contact_force``,
the Sample's ``contact_force`` less the walls': what the step that recorded it computed, the
net of its pair forces, whose sum with the walls' force and gravity is m a; frames.nc holds no
per-pair forces). ``dataset()`` is frames.nc;
``coupling.report.camera`` renders it and ``coupling.output.vtu`` writes its last frame for ParaView.

Frames are every ``stride``-th sample of the period, stride = round(samples per period /
frames_per_period) but at least 1: a camera films at a steady rate, and the frame count is
the nearest that the record rate allows (50 samples per period and 40 requested give all
50; 100 give 50, 200 give 40). The sample one period after the first is left out: it
shows the same phase as the first frame, and a looped animation would repeat it.

Velocities and kinetic energies are in the lab frame, as in the energy ledger and the
kinetic-energy profiles (``coupling.record.profiles``): the paper's Fig. 2 energies, and what
dissipates in collisions, are lab-frame. Positions, velocities, spins, energies and forces are
stored as float32: frames are for looking at (float32 resolves 4 nm in a 40 mm cup) and their
17 numbers a particle a frame take 46 MB for a 17 000-ball period of 40 frames, not 92; the
radii, the input of every length, stay float64.
"""

from __future__ import annotations


import numpy as np
import xarray as xr

from coupling.output import scalars
from coupling.output.cf import move_numbers

FRAMES_PER_PERIOD = 40


class FrameRecorder:
    """Sample callback keeping about ``frames_per_period`` frames of one drive period.

    ``frequency`` (Hz) and ``t_start`` (s, the time of the period's first sample) fix the
    period; ``mass`` (kg) and ``radius`` (m) are per particle. ``container`` (optional):
    inner_radius, inner_height, wall_thickness (m) and lid, stored as scalar variables
    (``container_*``, coupling.output.scalars.FRAMES) so that a renderer needs nothing but frames.nc."""

    def __init__(self, frames_per_period: int = FRAMES_PER_PERIOD, frequency: float = 0.0,
                 t_start: float = 0.0, *, mass, radius, container: dict | None = None):
        if int(frames_per_period) < 1:
            raise ValueError(f"frames_per_period = {frames_per_period}: must be >= 1")
        self.n_target = int(frames_per_period)
        self.frequency = float(frequency)
        self.t0 = float(t_start)
        self.mass = np.asarray(mass, float)
        self.radius = np.broadcast_to(np.asarray(radius, float), self.mass.shape).copy()
        self.container = dict(container or {})
        # without a drive there is no period: the frames then span what would be a 1 s "period"
        self.period = 1.0 / self.frequency if self.frequency > 0 else 1.0
        # sample times are t0 + step * dt in floating point: a sample meant to fall on a
        # target phase may land a few ulps before it
        self._tol = 1e-9 * self.period
        self._first = self._interval = None
        self._done = False
        self.stride = 1
        self.times, self.container_z, self.x, self.v = [], [], [], []
        self.w, self.wall_force, self.particle_force = [], [], []

    @property
    def done(self) -> bool:
        return self._done

    def __call__(self, s) -> None:
        if self._done:
            return
        t = float(s.time)
        if t + self._tol < self.t0:
            return
        if self._first is None:
            self._first = t
        elif t >= self._first + self.period - self._tol:
            self._done = True
            return
        else:
            if self._interval is None:
                # the record interval is only known from the second sample; frames keep
                # every stride-th sample so that they come at one steady camera rate
                self._interval = t - self._first
                self.stride = max(1, int(round(self.period / (self._interval * self.n_target))))
            if int(round((t - self._first) / self._interval)) % self.stride:
                return
        zc = float(s.container_z)
        x = np.array(s.x, dtype=np.float64)
        x[:, 2] -= zc
        self.times.append(t)
        self.container_z.append(zc)
        self.x.append(x.astype(np.float32))
        self.v.append(np.asarray(s.v, dtype=np.float32))
        self.w.append(np.asarray(s.w, dtype=np.float32))
        fw = np.asarray(s.wall_force_on_particles, dtype=np.float64).sum(axis=1)
        self.wall_force.append(fw.astype(np.float32))
        self.particle_force.append((np.asarray(s.contact_force, dtype=np.float64) - fw).astype(np.float32))

    def dataset(self) -> xr.Dataset:
        """frames.nc: dims frame, particle, component; SI units in ``units`` attributes."""
        n = self.mass.size
        k = len(self.times)
        t = np.array(self.times, dtype=np.float64)
        x = np.stack(self.x) if k else np.zeros((0, n, 3), np.float32)
        v = np.stack(self.v) if k else np.zeros((0, n, 3), np.float32)
        w = np.stack(self.w) if k else np.zeros((0, n, 3), np.float32)
        fw = np.stack(self.wall_force) if k else np.zeros((0, n, 3), np.float32)
        fp = np.stack(self.particle_force) if k else np.zeros((0, n, 3), np.float32)
        v64 = v.astype(np.float64)
        speed2 = np.einsum("fij,fij->fi", v64, v64)
        ke = 0.5 * self.mass[None, :] * speed2
        a = lambda units, name, **kw: {"units": units, "long_name": name, **kw}
        c = self.container
        attrs = {
            "frequency": self.frequency, "period": self.period, "t_start": self.t0,
            "frames_requested": self.n_target, "sample_stride": self.stride,
            "frame": "positions in the container frame (axis at x = y = 0, inner bottom at z = 0); "
                     "velocities and kinetic energies in the lab frame",
        }
        for key in ("inner_radius", "inner_height", "wall_thickness"):
            if key in c:
                attrs[f"container_{key}"] = float(c[key])
        if "lid" in c:
            attrs["container_lid"] = int(bool(c["lid"]))
        return move_numbers(xr.Dataset(
            {
                "position": (("frame", "particle", "component"), x,
                             a("m", "particle centre in the container frame")),
                "velocity": (("frame", "particle", "component"), v, a("m s-1", "particle velocity (lab frame)")),
                "speed": (("frame", "particle"), np.sqrt(speed2).astype(np.float32),
                          a("m s-1", "particle speed (lab frame)")),
                "kinetic_energy": (("frame", "particle"), ke.astype(np.float32),
                                   a("J", "translational kinetic energy of each particle, m |v|^2 / 2 (lab frame)")),
                "spin": (("frame", "particle", "component"), w, a("rad s-1", "particle angular velocity")),
                "wall_contact_force": (("frame", "particle", "component"), fw,
                                       a("N", "force of the walls (bottom, side, lid) on each particle at the frame")),
                "particle_contact_force": (("frame", "particle", "component"), fp,
                                           a("N", "net contact force of the other particles on each particle at "
                                             "the frame (sum of its pair forces)")),
                "container_z": (("frame",), np.array(self.container_z, dtype=np.float64),
                                a("m", "container displacement z_c (lab frame)")),
                "radius": (("particle",), self.radius.copy(), a("m", "particle radius")),
                "mass": (("particle",), self.mass.copy(), a("kg", "particle mass")),
            },
            coords={
                "time": ("frame", t, a("s", "time of the frame")),
                "phase": ("frame", (t - self.t0) / self.period,
                          a("1", "fraction of the drive period since the window start")),
                "particle": ("particle", np.arange(n), {"long_name": "particle index"}),
                "component": ("component", ["x", "y", "z"]),
            },
            attrs=attrs,
        ), scalars.FRAMES)
