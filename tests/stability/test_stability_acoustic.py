"""The k-Wave air field at its time-step bound: cfl = c dt / dx up to acoustic.field.CFL_MAX
gives a finite field whose radiated energy is still near the analytic one; above it a grid is
refused with a message naming cfl and the allowed range.

32³ grid, ppw 3 at 80 kHz (dx 1.43 mm), a 20 kHz tone burst well inside the band, 400 µs:
the pulse has left through the PML long before the end.
"""

from __future__ import annotations

import numpy as np
import pytest

from acoustic import field as F


from stability_support import burst_run  # noqa: E402


def test_field_at_the_cfl_bound_is_finite_and_bounded():
    g, res, peak, analytic = burst_run(F.CFL_MAX)
    assert g.cfl == pytest.approx(F.CFL_MAX)
    assert np.isfinite(peak).all()
    assert all(np.isfinite(p).all() and np.isfinite(u).all() for p, u in zip(res.surface.p, res.surface.un))
    # nothing grows: once the burst has gone out through the PML the box is quiet (measured
    # 1.2e-4 of the peak at cfl 1, 2.5e-6 at 0.3; 3e-3 at 1.05 and 1e-2 from 1.15, where the
    # PML fails)
    assert peak[-1] < 1e-3 * peak.max()
    # measured 0.994 at cfl 1 (0.980 at the default 0.3; 0.94 at 1.05, 0.50 at 1.1)
    assert res.energy() / analytic == pytest.approx(1.0, abs=0.03)


@pytest.mark.parametrize("cfl", [1.2, 2.0])
def test_grid_above_the_cfl_bound_is_refused(cfl):
    with pytest.raises(ValueError, match=r"cfl .*must be in \(0, 1\]"):
        F.grid_for(80e3, n=32, ppw=3, cfl=cfl, duration=400e-6)
    ok = F.grid_for(80e3, n=32, ppw=3, cfl=0.3, nt=10)
    # a grid built by hand with too long a step is refused as well
    with pytest.raises(ValueError, match="cfl"):
        F.FieldGrid(n=ok.n, dx=ok.dx, dt=cfl * ok.dx / ok.medium.c, nt=10)
