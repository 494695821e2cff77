"""write.py's config (conf/write.yaml) to the writer's calls: a character, a text or a user's strokes
(``write_text``), or one stroke image (``write_stroke``).  write.py and the page (calligraphy.app)
both call ``write``, after ``calligraphy.writing.refusal.refusal``."""

from __future__ import annotations

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from calligraphy.config.export import ExportConfig
from calligraphy.nets.writers import DEFAULT_CHARACTER_WRITER, DEFAULT_WRITER
from calligraphy.writing.character_writer import write_text
from calligraphy.writing.errors import WriteError
from calligraphy.writing.limits import WriteLimits
from calligraphy.writing.refusal import writes_characters
from calligraphy.writing.stroke import write_stroke
from calligraphy.writing.stroke_methods import STROKE_METHODS


def write(cfg: DictConfig) -> list[dict] | dict:
    """What the config asks: whole characters (a text's list of summaries, or one character's), or one stroke image."""
    return write_characters(cfg) if writes_characters(cfg) else write_image(cfg)


def warning_line(result: list[dict] | dict) -> str | None:
    """The run's status note as the one ``warning:`` line (a stroke written by an unfinished run), else None."""
    warning = result.get("warning") if isinstance(result, dict) else None  # a stroke's result; a character's has none
    return f"warning: {warning}: written with the actor as it was then" if warning else None


def given(cfg: DictConfig, key: str):
    """A value of the config, None where it is left at ``???``."""
    return None if OmegaConf.is_missing(cfg, key) else cfg[key]


def writer_of(cfg: DictConfig):
    """The writer ``checkpoint=`` names; where it names none and the method writes with a trained
    writer (policy), the shipped default: ``DEFAULT_CHARACTER_WRITER`` (every stroke type) for
    characters, ``DEFAULT_WRITER`` for a stroke image."""
    checkpoint = given(cfg, "checkpoint")
    method = STROKE_METHODS.get(cfg.method)
    if checkpoint is None and method is not None and method.needs_run:
        return DEFAULT_CHARACTER_WRITER if writes_characters(cfg) else DEFAULT_WRITER
    return checkpoint


def write_characters(cfg: DictConfig) -> list[dict] | dict:
    """``character=`` (with ``image=``: as that image shows it), ``text=`` (with ``font=``: as that font
    draws it) or ``strokes=``: a text's summaries, or the one character's."""
    text = cfg.character if cfg.character is not None else cfg.text
    if cfg.character is not None and len(str(cfg.character)) != 1:
        raise WriteError(f"character must be one character, got {cfg.character!r} (several: text=...)")
    results = write_text(
        None if text is None else str(text),
        strokes=cfg.strokes,
        image=given(cfg, "image"),
        font=cfg.font,
        font_index=cfg.font_index,
        checkpoint=writer_of(cfg),
        lift_m=cfg.travel.lift_m,
        travel_speed_m_s=cfg.travel.speed_m_s,
        travel_profile=cfg.travel.profile,
        resolution=cfg.resolution,
        fallback=cfg.fallback,
        **shared_settings(cfg),
    )
    return results if cfg.text is not None else results[0]


def write_image(cfg: DictConfig) -> dict:
    """``image=``: the one stroke it shows, by the run's policy or fitted to it."""
    return write_stroke(writer_of(cfg), cfg.image, stroke=cfg.stroke, **shared_settings(cfg))


def write_limits(cfg: DictConfig) -> WriteLimits:
    """conf/write.yaml's ``limits`` (calligraphy/config/limits.py), each checked."""
    try:
        return OmegaConf.to_object(cfg.limits)
    except (ValueError, OmegaConfBaseException) as e:
        raise WriteError(str(e).splitlines()[0]) from None


def shared_settings(cfg: DictConfig) -> dict:
    """The settings a stroke and a character take alike: the method, the out folder, the time law,
    the device, the ink's polarity, the seed, the export formats, the limits, the animation's frame rate and
    the waypoints of a method without a run."""
    return {
        "limits": write_limits(cfg),
        "method": cfg.method,
        "out_dir": cfg.out,
        "control_rate_hz": cfg.control_rate_hz,
        "speed_m_s": cfg.speed_m_s,
        "duration_s": cfg.duration_s,
        "profile": cfg.profile,
        "device": cfg.device,
        "invert": cfg.invert,
        "seed": cfg.seed,
        "formats": cfg.format,
        "export": export_settings(cfg),
        "gif_fps": cfg.gif_fps,
        "waypoints": cfg.waypoints,
    }


def export_settings(cfg: DictConfig) -> ExportConfig:
    """``export.*`` as the settings' dataclass, their checks' refusal as a WriteError."""
    try:
        return OmegaConf.to_object(cfg.export)
    except ValueError as e:
        raise WriteError(str(e)) from None
