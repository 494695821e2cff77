"""Trained writers as files anyone can open safely: a policy as ``model.safetensors`` + ``config.json``.

The layout is ``huggingface_hub``'s ``save_pretrained``/``from_pretrained`` (a folder with those two
files), so a writer can be pushed to a hub and fetched back with ``huggingface_hub.snapshot_download``
into a folder that ``load_pretrained`` reads; nothing here needs a network.  safetensors holds tensors
only, and JSON is data: loading a writer from a stranger runs none of their code (a run folder's
``policy.pt`` is read with ``torch.load(weights_only=True)`` for the same reason).

The package ships writers under ``calligraphy/pretrained/<name>/`` (``shipped_writers()``); the
``card`` in config.json says how each was trained and the fidelity it was measured at, which a test
re-measures on a fixed subset so that a replaced file cannot pass unnoticed.
"""

from __future__ import annotations

import json
from pathlib import Path

import safetensors.torch
import torch

from calligraphy.config.values import make_device
from calligraphy.core.checkpoint import write_atomic, write_json_atomic
from calligraphy.core.run_files import RunFolderError
from calligraphy.nets.policy import Policy

WEIGHTS, CONFIG_JSON = "model.safetensors", "config.json"
SHIPPED = Path(__file__).resolve().parent.parent / "pretrained"
FORMAT = "calligraphy-policy/1"  # config.json's "format": bumped when the files' meaning changes


def shipped_writers() -> dict[str, Path]:
    """The writers in the package: name -> folder."""
    return {p.name: p for p in sorted(SHIPPED.iterdir()) if (p / WEIGHTS).is_file() and (p / CONFIG_JSON).is_file()}


def is_pretrained_folder(folder) -> bool:
    folder = Path(folder)
    return folder.is_dir() and (folder / WEIGHTS).is_file() and (folder / CONFIG_JSON).is_file()


def save_pretrained(state: dict, folder, card: dict) -> Path:
    """``state`` as ``Policy.state_of`` gives it (or a run's policy.pt holds) into ``folder``; ``card``:
    how it was made (JSON-able).  The weights are written first, so a folder whose config.json exists
    is whole."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    tensors = {k: v.detach().cpu().contiguous() for k, v in state["actor"].items()}
    blob = safetensors.torch.save(tensors, metadata={"format": FORMAT})
    write_atomic(folder / WEIGHTS, lambda f: f.write(blob))
    meta = {k: state[k] for k in ("config", "classes", "paired", "fingerprint", "iterations")}
    write_json_atomic(folder / CONFIG_JSON, {"format": FORMAT, **meta, "card": card})
    return folder


def read_card(folder) -> dict:
    return _read_config(Path(folder))["card"]


def _read_config(folder: Path) -> dict:
    try:
        meta = json.loads((folder / CONFIG_JSON).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise RunFolderError(f"{folder / CONFIG_JSON} is unreadable ({type(e).__name__}: {e})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        got = meta.get("format") if isinstance(meta, dict) else type(meta).__name__
        raise RunFolderError(f"{folder / CONFIG_JSON} is not a writer of format {FORMAT} (format: {got!r})")
    return meta


def load_pretrained(folder, device: str | torch.device = "cpu") -> Policy:
    """The Policy in a ``save_pretrained`` folder; a RunFolderError naming anything wrong."""
    folder = Path(folder)
    try:
        device = make_device(str(device))
    except (ValueError, RuntimeError) as e:
        raise RunFolderError(f"device: {e}") from None
    meta = _read_config(folder)
    try:
        actor = safetensors.torch.load_file(folder / WEIGHTS)
    except Exception as e:  # safetensors raises its own SafetensorError and OSError alike: one meaning here
        raise RunFolderError(f"{folder / WEIGHTS} is corrupt or unreadable ({type(e).__name__}: {e})") from None
    try:
        return Policy.from_state({**meta, "actor": actor}, device)
    except (KeyError, RuntimeError, ValueError, TypeError) as e:
        raise RunFolderError(f"{folder} is incomplete or from another version ({type(e).__name__}: {e})") from None
