"""Where the project caches what is the same for every run on a data set (feature extractors, the
real-vs-real floor, fitted waypoints): ``$CALLIGRAPHY_CACHE``, else ``~/.cache/calligraphy``; and how a
cache file is read back: one that is truncated, overwritten or holds more than tensors is said in one
warning line naming it, and its owner rebuilds it (the rebuilt file replaces it atomically)."""

from __future__ import annotations

import logging
import os
from pathlib import Path

from calligraphy.core.safe_load import LoadError, load_tensors

log = logging.getLogger("calligraphy.cache")


def cache_dir() -> Path:
    return Path(os.environ.get("CALLIGRAPHY_CACHE", Path.home() / ".cache" / "calligraphy"))


def read_cached(path: Path, check, load=None):
    """The object cached at ``path`` (``load(path)``, by default a weights-only ``torch.load``), or None
    where there is none or it cannot be used: ``check(obj)`` raises ValueError, KeyError or TypeError
    for one of the wrong shape (a cache of another layout, or valid garbage); such a file and one that
    cannot be read are warned about and left for the caller to rebuild."""
    path = Path(path)
    if not path.is_file():
        return None
    try:
        obj = (load or (lambda p: load_tensors(p, what="cache file")))(path)
        check(obj)
    except LoadError as e:
        log.warning("%s: rebuilding it", e)
        return None
    except (OSError, ValueError, KeyError, TypeError, RuntimeError, AttributeError, IndexError) as e:
        # RuntimeError: load_state_dict's on a state of other shapes; the rest: a json or dict of other keys
        first = next((line.strip() for line in str(e).splitlines() if line.strip()), "")
        log.warning("cache file %s is damaged (%s: %s): rebuilding it", path, type(e).__name__, first[:160])
        return None
    return obj
