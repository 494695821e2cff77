"""Per-image fitting: the waypoints that make the simulated robot write a given stroke image.

``fit_strokes(images)`` runs gradient descent through the differentiable writer (``envs``) from
starts read off each image's skeleton; ``python -m calligraphy.fit`` is the command line.
"""

from calligraphy.config.fit import FitConfig
from calligraphy.fit.optimise import FitResult, fit_strokes, hard_iou

__all__ = ["FitConfig", "FitResult", "fit_strokes", "hard_iou"]
