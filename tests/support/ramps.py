"""Ramps (ldem.model.Ramp's face) that the verification tests share."""

from __future__ import annotations

import numpy as np


class CosineCycle:
    """A ramp: 0 -> 1 on a half cosine over t1, then 1 -> 1 - back on a half cosine over
    (t2 - t1), held after (no kink, so no inertial spike at the reversal)."""

    def __init__(self, t1, t2, back):
        self.t1, self.t2, self.back = t1, t2, back

    def values(self, t):
        t = np.asarray(t, float)
        up = 0.5 * (1.0 - np.cos(np.pi * np.clip(t / self.t1, 0.0, 1.0)))
        down = 0.5 * (1.0 - np.cos(np.pi * np.clip((t - self.t1) / (self.t2 - self.t1), 0.0, 1.0)))
        return up - self.back * down

    def __call__(self, t):
        return float(self.values(np.array([t]))[0])
