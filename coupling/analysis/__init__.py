"""From recorded series to results: impedance head, steadiness, shares, vibration states."""
