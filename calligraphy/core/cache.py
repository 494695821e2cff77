"""Where the project caches what is the same for every run on a data set (feature extractors, the
real-vs-real floor, fitted waypoints): ``$CALLIGRAPHY_CACHE``, else ``~/.cache/calligraphy``."""

from __future__ import annotations

import os
from pathlib import Path


def cache_dir() -> Path:
    return Path(os.environ.get("CALLIGRAPHY_CACHE", Path.home() / ".cache" / "calligraphy"))
