"""Write with the simulated robot: a given stroke, or whole characters stroke by stroke.

    python write.py image=<png> [stroke=j]                            # one stroke, by the shipped writer
    python write.py checkpoint=<run folder> image=<png> [stroke=j]     # ... by a run's actor
    python write.py method=fit image=<png>                            # ... fitted to the image itself, no run
    python write.py character=永                                      # a character of the built-in data
    python write.py character=永 method=oracle                        # ... by its oracle waypoints, no run
    python write.py image=yong.jpg character=永 method=refine          # a photo, scan or glyph of 永, as it shows it
    python write.py image=unknown.png                                 # a character not named: read, or split by its skeleton
    python write.py image=unknown.png character=? method=fit          # ... by any method (character=? : read it)
    python write.py text=永字八法 font=/path/Font.ttf method=fit          # each character as the font draws it
    python write.py text=永字八法 method=oracle                         # one out folder per character
    python write.py strokes=<folder> checkpoint=<run folder>          # a character the data lacks: 01_k.png, 02_j.png, ...
    python write.py strokes=<file>.svg method=fit                     # ... as one SVG file, one <path> per stroke
    python write.py character=永 method=oracle format=csv,svg,gcode,ros2,mp4   # the trajectory in every format

A stroke: ``waypoints.json``, ``joints.csv`` (joint angles at ``control_rate_hz``, with ``pen``) and
``preview.png`` into ``out`` (default ``<image folder>/<image stem>_write/``).  A character: the
same three plus ``writing.gif``, for the whole character as one arm trajectory, into ``out``
(default ``./<character>_write/``).  ``format=`` picks the trajectory's files in place of joints.csv
alone: ``strokes.svg``, ``writing.gcode``, ``joint_trajectory.yaml`` (ROS 2), ``writing.mp4``
(``calligraphy.writing.exports``; settings ``export.*``).  Settings and the time law: conf/write.yaml.  A Hydra entry
point like train.py, so the same ``key=value`` overrides work; a value with Chinese characters
(``character=永``, ``stroke=横``, a path) is quoted for Hydra here, so it can be typed as it is.  Any input it cannot
use: ``error: ...`` on stderr, exit code 1, nothing written.  From Python:
``calligraphy.writing.stroke.write_stroke``, ``write_character`` and ``write_text``
(``calligraphy.writing.character_writer``); from this config, ``calligraphy.writing.from_config``.
"""

from __future__ import annotations

import json
import re
import sys

import hydra
from omegaconf import DictConfig, OmegaConf

from calligraphy.config.export import parse_formats
from calligraphy.core.image_file import ImageFileError, check_image_file

CHARACTER_MODE = ("character", "text", "strokes")
UNQUOTED_TEXT = re.compile(r"^([\w.]+)=([^'\"].*)$")


def quote_text_values(argv: list[str]) -> list[str]:
    """Hydra's override grammar takes no CJK characters unquoted, and reads ``a,b`` as a sweep: quote
    such values (a character, a text, a class name, a path; ``format=csv,svg``)."""
    out = []
    for arg in argv:
        m = UNQUOTED_TEXT.match(arg)
        quote = m and "'" not in m.group(2) and (not m.group(2).isascii() or (m.group(1) == "format" and "," in arg))
        out.append(f"{m.group(1)}='{m.group(2)}'" if quote else arg)
    return out


def export_refusal(cfg: DictConfig) -> str | None:
    """What makes ``format=`` or the ``export.*`` settings unusable, or None."""
    try:
        parse_formats(cfg.format)
        OmegaConf.to_object(cfg.export)  # the settings' own checks (calligraphy/config/export.py)
    except ValueError as e:
        return str(e)
    return None


def unknown_character(cfg: DictConfig) -> bool:
    """``image=`` alone (no character, text, strokes, stroke class or run, method not fit): a whole character the
    user does not name, read from the image (a stroke image is written with checkpoint= or method=fit)."""
    alone = all(cfg[k] is None for k in (*CHARACTER_MODE, "stroke", "font"))
    return alone and not OmegaConf.is_missing(cfg, "image") and cfg.checkpoint is None and cfg.method != "fit"


def refusal(cfg: DictConfig) -> str | None:
    """What makes the arguments unusable, found without loading torch (so a typo answers at once), or None."""
    problem = export_refusal(cfg)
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


@hydra.main(config_path="conf", config_name="write", version_base="1.3")
def main(cfg: DictConfig):
    if unknown_character(cfg):  # read by the path that needs no run: refine from what the image gives
        cfg.character, cfg.method = "?", "refine" if cfg.method == "policy" else cfg.method
    problem = refusal(cfg)
    if problem is not None:
        print(f"error: {problem}", file=sys.stderr)
        sys.exit(1)
    # the writer loads torch and Warp: a refusal above answers in 1 s, the writer's first error in 5 s
    from calligraphy.writing.errors import WriteError  # noqa: PLC0415 (torch, Warp: 4 s; refusal() answers first)
    from calligraphy.writing.from_config import write_characters, write_image  # noqa: PLC0415 (as WriteError)

    try:
        result = write_characters(cfg) if any(cfg[k] is not None for k in CHARACTER_MODE) else write_image(cfg)
    except WriteError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(1)
    warning = result.get("warning") if isinstance(result, dict) else None  # a stroke's result; a character's has none
    if warning:
        print(f"warning: {warning}: written with the actor as it was then", file=sys.stderr)
    for summary in result if isinstance(result, list) else [result]:  # the exports' (a file too big for a tool)
        for line in summary.get("warnings", []):
            print(f"warning: {line}", file=sys.stderr)
    print(json.dumps(result, indent=1, ensure_ascii=False))
    return result


if __name__ == "__main__":
    sys.argv[1:] = quote_text_values(sys.argv[1:])
    main()
