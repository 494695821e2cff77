"""The fitter's settings, importable without torch (``calligraphy/config/schema.py`` types ``algorithm.fit`` with them)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class FitConfig:
    steps: int = 200  # Adam steps
    lr: float = 0.05  # on the action logits
    press_scales: tuple[float, ...] = (1.0, 0.6)  # starts: each scale of the skeleton's press depth, both directions
    chamfer_weight: float = 1.0  # w at the start (decays to 0 by chamfer_until)
    chamfer_until: float = 0.6  # fraction of the steps after which only the soft IoU is optimised
    edge_px_start: float = 3.0  # soft-edge width at the start, narrowed linearly to the brush's own
    cem_iterations: int = 0  # cross-entropy-method refinement around the best (0: off)
    cem_samples: int = 64
    cem_elites: int = 8
    cem_sigma: float = 0.02  # initial std in action units
    batch: int = 8192  # strokes x starts optimised at once
    seed: int = 0

    def __post_init__(self):
        if self.steps < 0 or self.batch < 1 or not self.press_scales or self.cem_iterations < 0:
            raise ValueError(f"bad fit settings: {self}")
