"""The terminal threshold of Eq. 8-10.

R_d = |L_{t-lag} - L_t| / |L_{t-lag}| on the critic loss, R_s the same on the discriminator's score of
the written images; tau = 1 (stop) when R_d <= tau_d and R_s <= tau_s.  The paper compares single
iterations (``window: 1``); a window averages the last ``window`` values on both sides, a reading that
keeps one noisy mini-batch from stopping a run (conf/algorithm/paper.yaml says which is used).
"""

from __future__ import annotations

import math
from collections import deque


class TerminalThreshold:
    def __init__(self, tau_d=0.03, tau_s=0.06, lag=100, window=1, min_iterations=0):
        if lag < 1 or window < 1:
            raise ValueError("lag and window must be >= 1")
        self.tau_d, self.tau_s, self.lag, self.window, self.min_iterations = tau_d, tau_s, lag, window, min_iterations
        self.losses: deque = deque(maxlen=lag + window)
        self.scores: deque = deque(maxlen=lag + window)
        self.iterations = 0
        self.r_d = self.r_s = math.inf

    @staticmethod
    def _ratio(values, lag, window) -> float:
        vals = list(values)
        now = sum(vals[-window:]) / window
        then = sum(vals[-window - lag : len(vals) - lag]) / window
        return abs((then - now) / then) if then != 0 else math.inf

    def update(self, critic_loss: float, score: float) -> bool:
        """Record iteration t's values; True when the run should stop (tau = 1)."""
        self.iterations += 1
        self.losses.append(float(critic_loss))
        self.scores.append(float(score))
        if len(self.losses) < self.lag + self.window:
            return False
        self.r_d = self._ratio(self.losses, self.lag, self.window)
        self.r_s = self._ratio(self.scores, self.lag, self.window)
        return self.iterations >= self.min_iterations and self.r_d <= self.tau_d and self.r_s <= self.tau_s

    def state_dict(self) -> dict:
        return {"losses": list(self.losses), "scores": list(self.scores), "iterations": self.iterations}

    def load_state_dict(self, state: dict) -> None:
        self.losses.extend(state["losses"])
        self.scores.extend(state["scores"])
        self.iterations = state["iterations"]
