"""Snapshots of the analysis window for the heat stage (coupling.stages.heat.HeatWindow)."""

from __future__ import annotations

import numpy as np
import xarray as xr

from dem.ledger import WALLS


class WindowRecorder:
    """Positions in the container frame at about ``count`` evenly spaced samples of the
    window, and the per-body heat booked at its ends (samples without heat booking are skipped).

    ``total_samples``: the window's sample count, or None when it is not known in advance (an
    "auto" window): snapshots are then kept every ``every`` samples from ``every = 1`` on, and
    each time 2 ``count`` are held every other one is dropped and ``every`` doubled, which
    leaves ``count`` to 2 ``count`` evenly spaced snapshots."""

    def __init__(self, total_samples: int | None, count: int = 20):
        self.adaptive = total_samples is None
        self.count = count
        self.every = 1 if self.adaptive else max(1, total_samples // max(count - 1, 1))
        self.k = 0
        self.positions, self.times = [], []
        self.first = self.last = None

    def __call__(self, s):
        if s.heat_particle is None:
            return
        if self.k % self.every == 0:
            x = s.x.copy()
            x[:, 2] -= s.container_z
            self.positions.append(x)
            self.times.append(s.time)
            if self.adaptive and len(self.positions) >= 2 * self.count:
                self.positions, self.times = self.positions[::2], self.times[::2]
                self.every *= 2
        self.k += 1
        book = (s.time, s.heat_particle, s.heat_wall)
        if self.first is None:
            self.first = book
        self.last = book

    def dataset(self) -> xr.Dataset:
        """Snapshot positions and times, and the window's mean heat rates per particle (W) and
        to the wall at each particle's contacts (W, by wall); empty without heat booking."""
        if self.first is None:
            return xr.Dataset()
        (t0, p0, w0), (t1, p1, w1) = self.first, self.last
        a = lambda units, name: {"units": units, "long_name": name}
        return xr.Dataset(
            {
                "position": (("snapshot", "particle", "component"), np.stack(self.positions),
                             a("m", "particle centre in the container frame (inner bottom at z = 0)")),
                "particle_power": (("particle",), (p1 - p0) / (t1 - t0),
                                   a("W", "mean heat rate booked to each particle")),
                "wall_power": (("particle", "wall"), (w1 - w0) / (t1 - t0),
                               a("W", "mean heat rate booked to the wall at each particle's contacts")),
            },
            coords={"snapshot_time": ("snapshot", np.array(self.times), a("s", "time of the snapshot")),
                    "wall": list(WALLS), "component": ["x", "y", "z"]},
        )
