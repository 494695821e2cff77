"""Every torch file the project reads back (checkpoint.pt, policy.pt, written.pt, the caches) is loaded
here, with ``weights_only=True``: tensors, numbers, strings and containers only, so a file from anyone
runs no code when opened.  A file that would need more (a pickle naming ``os.system`` or any other
global) is refused unread, and a damaged one is said to be so, each in one line naming the file."""

from __future__ import annotations

import pickle
from pathlib import Path

MESSAGE_CHARS = 160  # of torch's finding quoted in the line: the global it refused, or what it read


class LoadError(ValueError):
    """A file that cannot be loaded: damaged, or holding more than tensors and plain values."""


class RefusedFileError(LoadError):
    """A file whose pickle names a global beyond tensors and plain values: refused, nothing of it run."""


def load_tensors(path: str | Path, map_location="cpu", what: str = "file"):
    """``torch.load(path, weights_only=True)``; a LoadError in one line (``what`` names the file's kind)."""
    import torch  # noqa: PLC0415 (torch: 2 s; the run folder's checks, core/run_status.py, answer before it loads)

    path = Path(path)
    try:
        return torch.load(path, map_location=map_location, weights_only=True)
    except pickle.UnpicklingError as e:  # what weights_only refuses (an object that would run code), or garbage
        lines = [line.strip().rstrip(".") for line in str(e).splitlines() if line.strip()]
        refused = next((line for line in lines if "GLOBAL" in line), None)
        if refused is not None:
            raise RefusedFileError(
                f"{what} {path} holds more than tensors and plain values, refused unread ({refused[:MESSAGE_CHARS]})"
            ) from None
        found = next((line for line in lines if "Unsupported" in line), "not a pickle")
        raise LoadError(f"{what} {path} is corrupt or unreadable (UnpicklingError: {found[:MESSAGE_CHARS]})") from None
    except Exception as e:  # zip, EOF and torch errors all mean the same thing here: a damaged file
        first = next((line.strip() for line in str(e).splitlines() if line.strip()), "")
        raise LoadError(
            f"{what} {path} is corrupt or unreadable ({type(e).__name__}: {first[:MESSAGE_CHARS]})"
        ) from None
