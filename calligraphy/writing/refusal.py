"""What makes write.py's config (conf/write.yaml) unusable, found without loading torch or Warp, so a
typo answers at once: the command line (write.py) and the page (calligraphy.app) refuse with the same
words.  The writer's own refusals come later, as ``WriteError`` (calligraphy/writing/errors.py)."""

from __future__ import annotations

from omegaconf import DictConfig, OmegaConf

from calligraphy.core.image_file import ImageFileError, check_image_file

__all__ = ["CHARACTER_MODE", "refusal", "writes_characters"]

CHARACTER_MODE = ("character", "text", "strokes")


def writes_characters(cfg: DictConfig) -> bool:
    """Whether the config asks for whole characters (``character=``, ``text=``, ``strokes=``), not one stroke image."""
    return any(cfg[k] is not None for k in CHARACTER_MODE)


def refusal(cfg: DictConfig) -> str | None:
    """What makes the arguments unusable, or None."""
    modes = [k for k in CHARACTER_MODE if cfg[k] is not None]
    if len(modes) > 1:
        return f"give one of {', '.join(f'{k}=...' for k in CHARACTER_MODE)}, not {' and '.join(modes)}"
    if modes:
        return character_refusal(cfg, modes[0])
    if cfg.font is not None:
        return "font= draws the characters of text= (or character=): give text=<characters> with it"
    needs = ("checkpoint", "image") if cfg.method == "policy" else ("image",)
    missing = [k for k in needs if OmegaConf.is_missing(cfg, k)]
    if missing:
        return (
            f"give {' and '.join(f'{k}=...' for k in missing)} (python write.py checkpoint=<run folder> image=<png>, "
            "or method=fit image=<png>), or character=<character> (see conf/write.yaml)"
        )
    try:
        check_image_file(cfg.image)
    except ImageFileError as e:
        return str(e)
    return None


def character_refusal(cfg: DictConfig, mode: str) -> str | None:
    """What a character's arguments ask that no character path reads (an input dropped without a word)."""
    if cfg.stroke is not None:
        return f"stroke= has no effect with {mode}=: the data's decomposition gives each stroke's type"
    image = None if OmegaConf.is_missing(cfg, "image") else cfg.image
    if image is not None and mode != "character":
        return f"image= shows one character: give it with character=<that character>, not {mode}="
    if cfg.font is not None and mode == "strokes":
        return "font= draws the characters of text= or character=; strokes= gives its own"
    if image is not None:
        try:
            check_image_file(image)
        except ImageFileError as e:
            return str(e)
    return None
