"""Payoff scaling to [-1, 1] (paper eq. 4, after Graves et al. 2017).

``RewardScaler.scale(δR)`` appends the *raw* payoff to the history and maps it with the 20th
and 80th percentiles ``μ20``, ``μ80`` of every raw payoff so far, the current one included
(``{r_s ∀ s ≤ t}``)::

    r = −1                                 if δR < μ20
    r = +1                                 if δR > μ80
    r = 2 (δR − μ20) / (μ80 − μ20) − 1     otherwise

Percentiles: ``numpy.percentile`` with its default ``"linear"`` method (type 7 of Hyndman &
Fan). When ``μ80 == μ20`` — always at the first step, where the history is the one payoff,
and whenever at least 60 % of the payoffs tie — the third case would divide by zero; rgsc
returns 0.0 there (the payoff is then neither above μ80 nor below μ20, i.e. "typical").
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np


class RewardScaler:
    """Eq. 4 over the history of raw payoffs (stored raw, never scaled).

    ``window=None`` (the paper) uses every past payoff; an integer uses only the last
    ``window`` ones (Graves et al. keep a bounded reservoir; offered for long runs).
    """

    def __init__(self, low: float = 20.0, high: float = 80.0, window: int | None = None):
        if not 0.0 <= low < high <= 100.0:
            raise ValueError(f"need 0 <= low < high <= 100, got low={low!r}, high={high!r}")
        if window is not None and (isinstance(window, bool) or int(window) != window or window < 1):
            raise ValueError(f"window must be None or an integer >= 1, got {window!r}")
        self.low = float(low)
        self.high = float(high)
        self.window = None if window is None else int(window)
        self.history: list[float] = []

    def quantiles(self) -> tuple[float, float]:
        """``(μ_low, μ_high)`` of the current history (``ValueError`` if it is empty)."""
        if not self.history:
            raise ValueError("RewardScaler has no payoffs yet")
        h = np.asarray(self.history if self.window is None else self.history[-self.window :])
        lo, hi = np.percentile(h, [self.low, self.high])
        return float(lo), float(hi)

    def scale(self, delta_r: float) -> float:
        """Record the raw payoff ``delta_r`` and return it scaled to [-1, 1] by eq. 4."""
        try:
            x = float(delta_r)
        except (TypeError, ValueError):
            raise ValueError(f"payoff must be a finite number, got {delta_r!r}") from None
        if not math.isfinite(x):
            raise ValueError(f"payoff must be a finite number, got {delta_r!r}")
        self.history.append(x)
        lo, hi = self.quantiles()
        if x < lo:
            return -1.0
        if x > hi:
            return 1.0
        if hi <= lo:  # equal quantiles (e.g. the first step): no division by zero
            return 0.0
        # lo <= x <= hi, so this is in [-1, 1] up to rounding; clip the rounding away.
        return float(min(1.0, max(-1.0, 2.0 * (x - lo) / (hi - lo) - 1.0)))

    def state_dict(self) -> dict[str, Any]:
        return {
            "low": self.low,
            "high": self.high,
            "window": self.window,
            "history": list(self.history),
        }

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        self.__init__(state["low"], state["high"], state["window"])
        self.history = [float(x) for x in state["history"]]
