"""Temperature trend at rest and the time to a limit (pure; the controller's thermal-hop trigger).

Closed on the surface the rover heats at an almost constant rate (Q_R / C plus what leaks in:
14.4 K/h nominal), so a straight line fitted to the thermometer over the last `window_s`
predicts when it reaches the upper limit. The fit is least squares over every sample in the
window (thermometer noise 0.1 K over 10 min gives the slope to about 1e-4 K/s of 4e-3 K/s).
"""
from __future__ import annotations

import math
from collections import deque

from deprover_control.units import NS_PER_S


class TemperatureTrend:
    """Samples (t, T) while the rover rests closed; `reset()` whenever it does not."""

    def __init__(self, window_s: float) -> None:
        self.window_ns = int(window_s * NS_PER_S)
        self.samples: deque[tuple[int, float]] = deque()

    def reset(self) -> None:
        self.samples.clear()

    def add(self, t_ns: int, temp_k: float) -> None:
        if not math.isfinite(temp_k) or (self.samples and t_ns <= self.samples[-1][0]):
            return
        self.samples.append((t_ns, temp_k))
        while self.samples and t_ns - self.samples[0][0] > self.window_ns:
            self.samples.popleft()

    def span_s(self) -> float:
        return (self.samples[-1][0] - self.samples[0][0]) / NS_PER_S if len(self.samples) > 1 else 0.0

    def fit(self) -> tuple[float, float] | None:
        """(temperature now [K], rate [K/s]) of the least-squares line, at the last sample;
        None before half a window of samples."""
        if len(self.samples) < 3 or self.span_s() < 0.5 * self.window_ns / NS_PER_S:
            return None
        t_end = self.samples[-1][0]
        ts = [(t - t_end) / NS_PER_S for t, _ in self.samples]
        ys = [y for _, y in self.samples]
        n = len(ts)
        mt, my = sum(ts) / n, sum(ys) / n
        stt = sum((t - mt) ** 2 for t in ts)
        if stt <= 0.0:
            return None
        rate = sum((t - mt) * (y - my) for t, y in zip(ts, ys)) / stt
        return my - rate * mt, rate

    def time_to_s(self, limit_k: float) -> float:
        """Predicted time until the line reaches limit_k from below [s]: inf when it does not
        rise (or no fit yet), 0 when already there."""
        f = self.fit()
        if f is None:
            return math.inf
        now_k, rate = f
        if now_k >= limit_k:
            return 0.0
        return (limit_k - now_k) / rate if rate > 0.0 else math.inf
