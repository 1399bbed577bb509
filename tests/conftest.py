"""Repository-wide test settings.

``pytest.approx(x, rel=r)`` also accepts anything within an absolute 1e-12 of x, so on the
tiny quantities of this code (joules of sound, 1e-20 N² s² spectra) a relative tolerance
alone passes whatever the value. Here a relative tolerance given without ``abs`` means what it
says; a comparison with zero must name its ``abs``.
"""

import pytest

_approx = pytest.approx


def _strict_approx(expected, rel=None, abs=None, nan_ok=False):
    if rel is not None and abs is None:
        abs = 0.0
    return _approx(expected, rel=rel, abs=abs, nan_ok=nan_ok)


pytest.approx = _strict_approx
