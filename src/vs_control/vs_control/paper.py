"""The controllers exactly as the paper prints them (eq. 3 and 4), for comparison with synthesis.

Eq. (3): U[k] = -1/4 U[k-1] + 3/4 U[k-2] + (1/(2K)) (5 E[k] - 3 E[k-1])
Eq. (4): U[k] = U[k-1] + (1/K) (2 E[k] - E[k-1])
In S u = R e form, S = 1 - sum(a_i z^-i) for U[k] = sum(a_i U[k-i]) + ...
"""

from __future__ import annotations

import numpy as np

from .synthesis import Controller


def printed_eq3(gain: float, dt: float) -> Controller:
    """Eq. (3) as printed: S = 1 + 1/4 z^-1 - 3/4 z^-2, R = T = (5 - 3 z^-1) / (2K)."""
    r = np.array([5.0, -3.0]) / (2.0 * gain)
    return Controller("deadbeat", np.array([1.0, 0.25, -0.75]), r, r.copy(), dt)


def printed_eq4(gain: float, dt: float) -> Controller:
    """Eq. (4) as printed: S = 1 - z^-1, R = T = (2 - z^-1) / K."""
    r = np.array([2.0, -1.0]) / gain
    return Controller("deadbeat", np.array([1.0, -1.0]), r, r.copy(), dt)
