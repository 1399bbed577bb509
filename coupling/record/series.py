"""The time series of the analysis window: what dem.nc holds, one row per ``dem.Sample``."""

from __future__ import annotations

import numpy as np
import xarray as xr

from dem import ledger as L


class SeriesRecorder:
    """Collects samples of the analysis window; ``dataset()`` turns them into dem.nc."""

    def __init__(self):
        self.rows = []

    def __call__(self, s):
        self.rows.append({
            "time": s.time, "z": s.container_z, "v": s.container_v, "a": s.container_a,
            "bed_force": s.bed_force, "bed_force_by_wall": s.bed_force_by_wall,
            "ke_t": s.kinetic_translational, "ke_r": s.kinetic_rotational,
            "pe": s.potential, "el": s.elastic, "ledger": s.ledger,
            "pp": s.pp_contacts, "pw": s.pw_contacts,
        })

    @staticmethod
    def interval_mean(t, impulse_on_particles):
        """Force of the bed on each wall, z: minus the particles' impulse over each interval."""
        out = np.full(impulse_on_particles.shape, np.nan)
        if len(t) > 1:
            out[1:] = -np.diff(impulse_on_particles, axis=0) / np.diff(t)[:, None]
        return out

    def dataset(self) -> xr.Dataset:
        r = self.rows
        col = lambda k: np.array([row[k] for row in r])
        t = col("time")
        led = col("ledger").reshape(len(r), -1) if r else np.zeros((0, L.NLEDGER))
        nc, nm = L.DISSIPATION_SHAPE
        diss = led[:, L.DISSIPATION].reshape(-1, nc, nm).transpose(0, 2, 1) if r else np.zeros((0, nm, nc))
        var = lambda data, dims, units, name: (dims, data, {"units": units, "long_name": name})
        nw = len(L.WALLS)
        return xr.Dataset(
            {
                "container_z": var(col("z"), ("time",), "m", "container displacement z_c(t)"),
                "container_v": var(col("v"), ("time",), "m s-1", "container velocity"),
                "container_a": var(col("a"), ("time",), "m s-2", "container acceleration"),
                "bed_force": var(col("bed_force").reshape(-1, 3), ("time", "component"), "N",
                                 "force of the bed on the container (all walls)"),
                "bed_force_by_wall": var(col("bed_force_by_wall").reshape(-1, nw, 3),
                                         ("time", "wall", "component"), "N", "force of the bed on each wall"),
                "kinetic_energy_translational": var(col("ke_t"), ("time",), "J", "translational kinetic energy"),
                "kinetic_energy_rotational": var(col("ke_r"), ("time",), "J", "rotational kinetic energy"),
                "potential_energy": var(col("pe"), ("time",), "J", "gravitational potential energy, m g z"),
                "elastic_energy": var(col("el"), ("time",), "J", "elastic energy in contacts (normal + tangential)"),
                "dissipation_cumulative": var(diss, ("time", "mechanism", "contact"), "J",
                                              "cumulative dissipation since the start of the drive"),
                "input_work_cumulative": var(led[:, L.INPUT_WORK], ("time",), "J",
                                             "cumulative work of the container on the bed"),
                "bed_force_mean": var(self.interval_mean(t, led[:, L.WALL_IMPULSE]), ("time", "wall"), "N",
                                      "z force of the bed on each wall averaged over the record interval "
                                      "ending at this sample (impulse / interval; NaN at the first sample)"),
                "air_drag_cumulative": var(led[:, L.AIR_DRAG], ("time",), "J",
                                           "cumulative work of the interstitial air's drag on the bed relative to "
                                           "the air (0 with air.drag = off)"),
                "spring_exchange_cumulative": var(led[:, L.SPRING_EXCHANGE], ("time", "contact"), "J",
                                                  "cumulative energy absorbed by tangential springs through "
                                                  "the change of their stiffness with the overlap"),
                "contacts": var(np.stack([col("pp"), col("pw")], axis=-1).reshape(-1, 2),
                                ("time", "contact"), "1", "number of contacts"),
            },
            coords={"time": ("time", t, {"units": "s"}), "mechanism": list(L.MECHANISMS),
                    "contact": list(L.CONTACTS), "wall": list(L.WALLS), "component": ["x", "y", "z"]},
        )
