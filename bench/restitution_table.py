"""Write dem/data/calibrated_beta.json: the calibrated damping ratio for a grid of restitution
coefficients (0.05 ... 0.99 by 0.01), so that a run looks them up instead of inverting the
restitution ODE (~0.3 s each) at every start.

Each beta is what ``dem.restitution.solve_beta`` gives, stored with ``repr`` (exact); the file
records the solver settings, and ``calibrated_beta`` ignores a file made with other ones.
tests/dem/test_restitution_table.py re-solves a few entries. Usage: python bench/restitution_table.py
"""

from __future__ import annotations

import json
from pathlib import Path
import sys
import time

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dem.restitution import SOLVER, TABLE, solve_beta  # noqa: E402

GRID = [round(0.05 + 0.01 * k, 2) for k in range(95)]  # 0.05 ... 0.99


def main():
    t0 = time.perf_counter()
    beta = {repr(e): repr(solve_beta(e)) for e in GRID}
    TABLE.parent.mkdir(parents=True, exist_ok=True)
    doc = {"about": "calibrated damping ratio beta(e) of dem.restitution, written by bench/restitution_table.py",
           "solver": SOLVER, "beta": beta}
    TABLE.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"wrote {TABLE}: {len(beta)} values in {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
