"""Mapping from the requested restitution coefficient e to the damping ratio beta.

EDEM (and the paper) use beta = ln e / sqrt(ln^2 e + pi^2), which is exact for a *linear*
spring–dashpot but only approximate for the Hertz spring with damping
c = 2 sqrt(5/6) |beta| sqrt(S_n m*). For that law the rebound does not depend on impact
velocity, stiffness or mass (Tsuji et al. 1992): with delta = L x and t = T tau,

    x'' + sqrt(5) |beta| x^{1/4} x' + x^{3/2} = 0,   x(0) = 0, x'(0) = 1,

and the total normal force x^{3/2} + sqrt(5)|beta| x^{1/4} x' is clipped at zero (no
cohesion), as in the kernels. ``realised_restitution(beta)`` integrates this ODE with a
tight tolerance; ``calibrated_beta(e)`` inverts it, so that the realised e equals the
requested one (the "calibrated" mapping, a case option).

The inversion takes ~0.3 s per value (some 40 ODE solves), so ``calibrated_beta`` looks e up
first in ``data/calibrated_beta.json``: the betas this same inversion gave for a grid of e
(0.05 ... 0.99 by 0.01, written by ``bench/restitution_table.py``), keyed by ``repr(e)`` and
stored with ``repr`` (so exactly), with the solver settings they were made with. The file is
data only (JSON); an e not in it, or a file made with other settings, is inverted here.
"""

from functools import lru_cache
import json
import math
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq


def edem_beta(e: float) -> float:
    """The EDEM/paper damping ratio for restitution e (0 < e <= 1)."""
    if e >= 1.0:
        return 0.0
    le = math.log(e)
    return le / math.sqrt(le * le + math.pi * math.pi)


# how realised_restitution and calibrated_beta solve; the table holds betas made with these
SOLVER = {"method": "DOP853", "rtol": 1e-11, "atol": 1e-14, "bracket": [-50.0, 0.0], "xtol": 1e-13}
TABLE = Path(__file__).with_name("data") / "calibrated_beta.json"


@lru_cache(maxsize=256)
def realised_restitution(beta: float) -> float:
    """Rebound/impact speed ratio of the continuous Hertz + damping law for ratio beta."""
    g = math.sqrt(5.0) * abs(beta)

    def rhs(_t, y):
        x, u = y
        xp = max(x, 0.0)
        f = xp**1.5 + g * xp**0.25 * u
        return [u, -max(f, 0.0)]

    def separated(_t, y):
        return y[0]

    separated.terminal = True
    separated.direction = -1
    # start just inside contact: x(t) ~ t for small t (the x^{1/4} term is integrable)
    t0 = 1e-9
    sol = solve_ivp(rhs, (t0, 50.0), [t0, 1.0], events=separated, rtol=SOLVER["rtol"], atol=SOLVER["atol"],
                    method=SOLVER["method"])
    if sol.t_events[0].size == 0:  # over-damped: never separates
        return 0.0
    return float(-sol.y_events[0][0][1])


def solve_beta(e: float) -> float:
    """Invert realised_restitution(beta) = e for 0 < e < 1 (what the table holds)."""
    lo, hi = SOLVER["bracket"]
    return brentq(lambda b: realised_restitution(b) - e, lo, hi, xtol=SOLVER["xtol"])


@lru_cache(maxsize=1)
def _table() -> dict:
    try:
        data = json.loads(TABLE.read_text())
    except (OSError, ValueError):
        return {}
    if data.get("solver") != SOLVER:  # made with other settings: its betas are not this code's
        return {}
    return {k: float(v) for k, v in data.get("beta", {}).items()}


@lru_cache(maxsize=None)
def calibrated_beta(e: float) -> float:
    """beta for which the realised restitution of the Hertz law equals e."""
    if e >= 1.0:
        return 0.0
    if not 0.0 < e < 1.0:
        raise ValueError(f"restitution {e} outside (0, 1]")
    beta = _table().get(repr(float(e)))
    return beta if beta is not None else solve_beta(e)


def damping_ratio(e: float, mapping: str) -> float:
    """beta for restitution e under the named mapping ('edem' or 'calibrated')."""
    if mapping == "edem":
        return edem_beta(e)
    if mapping == "calibrated":
        return calibrated_beta(e)
    raise ValueError(f"unknown restitution mapping {mapping!r}")


def restitution_table(es=np.linspace(0.1, 0.99, 19)) -> dict:
    """Realised restitution of the EDEM mapping over a range of requested e."""
    es = np.asarray(es, dtype=float)
    return {"requested": es, "realised_edem": np.array([realised_restitution(edem_beta(e)) for e in es])}
