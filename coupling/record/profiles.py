"""Kinetic-energy profiles against height at chosen phases, and the granular temperature.

The paper names its vibration states from kinetic-energy profiles along z at t = 0.5 T
(Fig. 2). Here every sample of the analysis window that falls on a requested phase of the
drive period is binned by the particle's height above the container bottom (bins one
particle diameter tall), and the per-bin sums are averaged over the analysis periods.

Granular temperature is the mean square velocity fluctuation about the bed's mean velocity,
T_g = <|v - <v>|²> / 3 (m² s⁻²), the usual kinetic definition; it is recorded at every sample.
"""

from __future__ import annotations

import numpy as np
import xarray as xr


class ProfileRecorder:
    def __init__(self, *, mass, radius, inertia, height, diameter, frequency, t_start, samples_per_period,
                 phases):
        self.mass = np.asarray(mass)
        self.inertia = np.asarray(inertia)
        self.edges = np.arange(0.0, height + diameter, diameter)
        self.f = frequency
        self.t0 = t_start
        self.spp = samples_per_period
        self.phases = tuple(phases)
        self.slots = {int(round(p * samples_per_period)) % max(samples_per_period, 1): k
                      for k, p in enumerate(self.phases)}
        nb, nph = self.edges.size - 1, len(self.phases)
        self.ke_t = np.zeros((nph, nb))
        self.ke_r = np.zeros((nph, nb))
        self.count = np.zeros((nph, nb))
        self.visits = np.zeros(nph, dtype=int)
        self.t_gran = []
        self.times = []

    def __call__(self, s):
        v = s.v
        dv = v - (self.mass[:, None] * v).sum(0) / self.mass.sum()
        self.t_gran.append(float(np.einsum("ij,ij->", dv, dv)) / (3.0 * v.shape[0]) if v.size else 0.0)
        self.times.append(s.time)
        if not self.spp:
            return
        k = int(round((s.time - self.t0) * self.f * self.spp)) % self.spp
        if k not in self.slots:
            return
        p = self.slots[k]
        h = s.x[:, 2] - s.container_z
        b = np.clip(np.searchsorted(self.edges, h, side="right") - 1, 0, self.edges.size - 2)
        ket = 0.5 * self.mass * np.einsum("ij,ij->i", v, v)
        ker = 0.5 * self.inertia * np.einsum("ij,ij->i", s.w, s.w)
        np.add.at(self.ke_t[p], b, ket)
        np.add.at(self.ke_r[p], b, ker)
        np.add.at(self.count[p], b, 1.0)
        self.visits[p] += 1

    def dataset(self) -> xr.Dataset:
        centres = 0.5 * (self.edges[1:] + self.edges[:-1])
        visits = np.maximum(self.visits, 1)[:, None]
        a = lambda units, name: {"units": units, "long_name": name}
        return xr.Dataset(
            {
                "ke_profile_translational": (("phase", "height"), self.ke_t / visits,
                                             a("J", "translational kinetic energy of the particles in each height bin")),
                "ke_profile_rotational": (("phase", "height"), self.ke_r / visits,
                                          a("J", "rotational kinetic energy of the particles in each height bin")),
                "particles_per_bin": (("phase", "height"), self.count / visits,
                                      a("1", "mean number of particles in each height bin")),
                "granular_temperature": (("time",), np.array(self.t_gran),
                                         a("m2 s-2", "<|v - <v>|^2>/3 over all particles")),
            },
            coords={"phase": ("phase", np.array(self.phases), {"units": "1", "long_name": "fraction of the drive period"}),
                    "height": ("height", centres, {"units": "m", "long_name": "height above the container bottom (bin centre)"}),
                    "time": ("time", np.array(self.times), {"units": "s"})},
        )
