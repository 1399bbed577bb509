"""Effective conductivity of a settled DEM bed through the heat model's contact network.

A settled packing of 2 mm steel balls in air, its links built by the heat stage
(coupling.stages.heat.pair_links: solid spot + gas gap with rarefaction, softened-stiffness
correction), bottom layer held at 1 K, top layer at 0: the steady heat flow over the core's
temperature gradient is the bed's effective conductivity, which must fall in the band of the
Zehner–Schlünder model for its porosity and k_s/k_f.
"""

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.linalg import spsolve

from coupling.case import resolve_case
from coupling.stages.heat import HeatWindow, pair_links
from dem.model import Container, Drive, Elastic, Friction, build_model, rayleigh_time
from dem.packing import settled_bed
from thermal.air import Air

R, N, RC, SCALE = 1.0e-3, 800, 9.0e-3, 0.01


def zehner_schlunder(eps: float, kappa: float, shape: float = 1.25) -> float:
    """k_bed / k_fluid of Zehner & Schlünder (1970) for spheres (C = 1.25), no radiation."""
    b = shape * ((1.0 - eps) / eps) ** (10.0 / 9.0)
    r = b / kappa
    inner = ((1.0 - 1.0 / kappa) * b / (1.0 - r) ** 2) * math.log(kappa / b) - (b + 1.0) / 2.0 - (b - 1.0) / (1.0 - r)
    return 1.0 - math.sqrt(1.0 - eps) + math.sqrt(1.0 - eps) * 2.0 / (1.0 - r) * inner


def test_settled_bed_conductivity_in_zehner_schlunder_band(tmp_path):
    steel, pmma = Elastic(7800.0, 2.06e11, 0.3), Elastic(1190.0, 1.204e9, 0.37)
    fr = Friction(0.92, 0.3, 0.01)
    m = build_model(np.full(N, R), steel, pmma, fr, fr, Container(RC, 0.05, False), Drive(0.0, 0.0),
                    0.2 * rayleigh_time(R, steel, SCALE), stiffness_scale=SCALE)
    x, _ = settled_bed(m, 4, cache_dir=tmp_path)
    case = resolve_case({
        "case": {"name": "bed"}, "particles": {"material": "steel_304", "diameter": 2 * R, "count": N},
        "container": {"material": "pmma", "inner_diameter": 2 * RC, "inner_height": 0.05,
                      "wall_thickness": 3e-3, "lid": False},
        "drive": {"frequency": 100.0, "gamma": 1.0, "transient_periods": 1, "analysis_periods": 1}}, Path("."))
    window = HeatWindow(positions=x[None], times=np.array([0.0]), radius=np.full(N, R),
                        particle_power=np.zeros(N), wall_power=np.zeros((N, 3)), input_power=0.0,
                        stiffness_scale=SCALE)
    links = pair_links(window, case, gap_cutoff=1.0)  # gaps up to a radius: all the gas path
    i, j, h = links.i, links.j, links.conductance
    lap = coo_matrix((np.r_[-h, -h, h, h], (np.r_[i, j, i, j], np.r_[j, i, i, j])), shape=(N, N)).tocsr()
    z = x[:, 2]
    hot, cold = z < 3 * R, z > z.max() - 3 * R
    t = np.where(hot, 1.0, 0.0)
    free = ~(hot | cold)
    t[free] = spsolve(lap[free][:, free].tocsc(), -lap[free][:, ~free] @ t[~free])
    z_mid = 0.5 * (z[hot].mean() + z[cold].mean())
    cross = (z[i] < z_mid) != (z[j] < z_mid)
    flow = abs(np.sum(h[cross] * (t[i[cross]] - t[j[cross]])))
    rr = np.hypot(x[:, 0], x[:, 1])
    core = free & (rr < RC - 3 * R)  # the wall layer is looser: take the gradient in the core
    grad = abs(np.polyfit(z[core], t[core], 1)[0])
    k_bed = flow / (math.pi * RC**2 * grad)
    top = z.max()
    band = (z > 0.3 * top) & (z < 0.7 * top) & (rr < RC - 3 * R)
    solid = band.sum() * (4.0 / 3.0) * math.pi * R**3 / (math.pi * (RC - 3 * R) ** 2 * 0.4 * top)
    k_air = Air(293.15).conductivity
    zs = zehner_schlunder(1.0 - solid, 16.2 / k_air) * k_air
    print(f"solid fraction {solid:.3f}, k_bed {k_bed:.3f} W/mK, Zehner–Schlünder {zs:.3f} W/mK")
    # ZS carries no contact spots and no rarefaction, and packed-bed measurements scatter
    # around ZS-type models by some tens of per cent (Tsotsas & Martin 1987): ±30 % is the band
    assert k_bed == pytest.approx(zs, rel=0.3)
    # and the bed conducts an order of magnitude better than still air, far below steel
    assert 5 * k_air < k_bed < 0.1 * 16.2
