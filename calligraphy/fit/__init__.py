"""Per-image fitting: the waypoints that make the simulated robot write a given stroke image.

``fit_strokes(images)`` runs gradient descent through the differentiable writer (``envs``) from
starts read off each image's skeleton; ``python -m calligraphy.fit`` is the command line.
"""

from calligraphy.config.fit import FitConfig

__all__ = ["FitConfig", "FitResult", "fit_strokes", "hard_iou"]


def __getattr__(name):  # the fitter itself loads torch and the writer: on first use
    if name in ("FitResult", "fit_strokes", "hard_iou"):
        from calligraphy.fit import optimise

        return getattr(optimise, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
