"""What makes write.py's config (conf/write.yaml) unusable, found without loading torch or Warp, so a
typo answers at once: the command line (write.py) and the page (calligraphy.app) refuse with the same
words.  The writer's own refusals come later, as ``WriteError`` (calligraphy/writing/errors.py)."""

from __future__ import annotations

from omegaconf import DictConfig, OmegaConf

from calligraphy.config.export import parse_formats
from calligraphy.core.image_file import ImageFileError, check_image_file

__all__ = ["CHARACTER_MODE", "refusal", "unknown_character", "writes_characters"]

CHARACTER_MODE = ("character", "text", "strokes")


def writes_characters(cfg: DictConfig) -> bool:
    """Whether the config asks for whole characters (``character=``, ``text=``, ``strokes=``), not one stroke image."""
    return any(cfg[k] is not None for k in CHARACTER_MODE)


def unknown_character(cfg: DictConfig) -> bool:
    """``image=`` alone (no character, text, strokes, stroke class or run, method not fit): a whole character the
    user does not name, read from the image (a stroke image is written with checkpoint= or method=fit)."""
    alone = all(cfg[k] is None for k in (*CHARACTER_MODE, "stroke", "font"))
    return alone and not OmegaConf.is_missing(cfg, "image") and cfg.checkpoint is None and cfg.method != "fit"


def export_refusal(cfg: DictConfig) -> str | None:
    """What makes ``format=`` or the ``export.*`` settings unusable, or None."""
    try:
        parse_formats(cfg.format)
        OmegaConf.to_object(cfg.export)  # the settings' own checks (calligraphy/config/export.py)
    except ValueError as e:
        return str(e)
    return None


def trained_writer_waypoints(given: str, option: str) -> str:
    """The one line for a waypoint count given where a trained writer writes (its N is its own): ``given``
    as the user wrote it (``waypoints=8``, ``--waypoints 8``), ``option`` the setting to leave out."""
    return (
        f"{given} sets the methods without a run (fit, oracle, refine from an image): "
        f"a trained writer's actor writes its own robot.n_waypoints; leave {option} out"
    )


def waypoints_refusal(cfg: DictConfig) -> str | None:
    """``waypoints=`` where a trained actor writes (a run's or a shipped writer's N is its own), or None."""
    if cfg.get("waypoints") is None:
        return None
    if cfg.checkpoint is not None or cfg.method == "policy":
        return trained_writer_waypoints(f"waypoints={cfg.waypoints}", "waypoints=")
    return None


def refusal(cfg: DictConfig) -> str | None:
    """What makes the arguments unusable, found without loading torch (so a typo answers at once), or None."""
    problem = export_refusal(cfg) or waypoints_refusal(cfg)
    if problem is not None:
        return problem
    modes = [k for k in CHARACTER_MODE if cfg[k] is not None]
    if len(modes) > 1:
        return f"give one of {', '.join(f'{k}=...' for k in CHARACTER_MODE)}, not {' and '.join(modes)}"
    if modes:
        return character_refusal(cfg, modes[0])
    if cfg.font is not None:
        return "font= draws the characters of text= (or character=): give text=<characters> with it"
    if OmegaConf.is_missing(cfg, "image"):
        return (
            "give image=<png> (python write.py image=<png> stroke=j, written by the shipped writer; "
            "checkpoint=<run folder> for your own), or character=<character> (see conf/write.yaml)"
        )
    return image_refusal(cfg, cfg.image)


def image_refusal(cfg: DictConfig, image) -> str | None:
    """What is wrong with the image file, from its header and within the limits, or None."""
    try:
        limits = cfg.limits
        check_image_file(image, limits.max_image_bytes, limits.max_image_side_px, limits.max_image_pixels)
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
        return image_refusal(cfg, image)
    return None
