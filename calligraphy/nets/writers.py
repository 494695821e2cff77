"""A writer by whatever name the user gives it: a shipped writer's name (``best``), a
``save_pretrained`` folder (``model.safetensors`` + ``config.json``, e.g. one fetched from a hub),
or a run folder of train.py (its ``policy.pt``, or its ``checkpoint.pt``)."""

from __future__ import annotations

from pathlib import Path

import torch

from calligraphy.core.run_files import RunFolderError
from calligraphy.nets.policy import Policy, load_run_policy
from calligraphy.nets.pretrained import is_pretrained_folder, load_pretrained, shipped_writers

# load_policy() with no name, and write.py's stroke image without checkpoint=: the best recipe on the paper's six
# classes, which writes them better than the all-types writer does (RESULTS.md, "The shipped writers")
DEFAULT_WRITER = "best"
# write.py's characters (character=, text=, strokes=) without checkpoint=: a character needs every stroke type
DEFAULT_CHARACTER_WRITER = "best_all_types"


def writer_folder(writer: str | Path) -> tuple[Path, bool]:
    """Where ``writer`` lives and whether it is a pretrained folder (else a run folder); a shipped
    name is looked up first, so ``best`` is the package's even where ./best exists (write ./best/ then)."""
    shipped = shipped_writers()
    if str(writer) in shipped:
        return shipped[str(writer)], True
    folder = Path(writer)
    if is_pretrained_folder(folder):
        return folder, True
    if not folder.exists() and "/" not in str(writer) and not str(writer).endswith(".pt"):
        raise RunFolderError(
            f"no writer named {writer!r}: the shipped writers are {', '.join(shipped) or 'none'}; "
            "or give a run folder of train.py, or a folder with model.safetensors and config.json"
        )
    return folder, False


def load_policy(writer: str | Path = DEFAULT_WRITER, device: str | torch.device = "cpu") -> Policy:
    """The writer's Policy: ``policy(images (N, 1, H, W), labels (N,)) -> actions (N, 3 * n_waypoints)``;
    a RunFolderError naming anything wrong."""
    folder, pretrained = writer_folder(writer)
    return load_pretrained(folder, device) if pretrained else load_run_policy(folder, device)
