"""Where the project's Hydra configs live: the one place that knows the checkout's layout."""

from pathlib import Path

CONF = Path(__file__).resolve().parents[2] / "conf"  # conf/ beside the package (an editable install)
