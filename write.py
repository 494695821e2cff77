"""Write with the simulated robot: a given stroke, or whole characters stroke by stroke.

    python write.py checkpoint=<run folder> image=<png> [stroke=j]     # one stroke, by the run's actor
    python write.py method=fit image=<png>                            # ... fitted to the image itself, no run
    python write.py character=永 checkpoint=<run folder>              # a character of the built-in data
    python write.py character=永 method=oracle                        # ... by its oracle waypoints, no run
    python write.py text=永字八法 method=oracle                         # one out folder per character
    python write.py strokes=<folder> checkpoint=<run folder>          # a character the data lacks: 01_k.png, 02_j.png, ...
    python write.py strokes=<file>.svg method=fit                     # ... as one SVG file, one <path> per stroke

A stroke: ``waypoints.json``, ``joints.csv`` (joint angles at ``control_rate_hz``, with ``pen``) and
``preview.png`` into ``out`` (default ``<image folder>/<image stem>_write/``).  A character: the
same three plus ``writing.gif``, for the whole character as one arm trajectory, into ``out``
(default ``./<character>_write/``).  Settings and the time law: conf/write.yaml.  A Hydra entry
point like train.py, so the same ``key=value`` overrides work; a value with Chinese characters
(``character=永``, ``stroke=横``, a path) is quoted for Hydra here, so it can be typed as it is.  Any input it cannot
use: ``error: ...`` on stderr, exit code 1, nothing written.  From Python:
``calligraphy.writing.stroke.write_stroke``, ``write_character`` and ``write_text``.
"""

from __future__ import annotations

import json
import re
import sys

import hydra
from omegaconf import DictConfig, OmegaConf

CHARACTER_MODE = ("character", "text", "strokes")
UNQUOTED_TEXT = re.compile(r"^([\w.]+)=([^'\"].*)$")


def quote_text_values(argv: list[str]) -> list[str]:
    """Hydra's override grammar takes no CJK characters unquoted: quote such values (a character, a
    text, a class name, a path)."""
    out = []
    for arg in argv:
        m = UNQUOTED_TEXT.match(arg)
        out.append(f"{m.group(1)}='{m.group(2)}'" if m and not m.group(2).isascii() and "'" not in m.group(2) else arg)
    return out


def _value(cfg, key):
    return None if OmegaConf.is_missing(cfg, key) else cfg[key]


def write_characters(cfg: DictConfig) -> list[dict] | dict:
    from calligraphy.writing.character_writer import write_text
    from calligraphy.writing.errors import WriteError
    from calligraphy.writing.stroke_methods import STROKE_METHODS

    given = [k for k in CHARACTER_MODE if cfg[k] is not None]
    if len(given) > 1:
        raise WriteError(f"give one of {', '.join(f'{k}=...' for k in CHARACTER_MODE)}, not {' and '.join(given)}")
    method = STROKE_METHODS.get(cfg.method)
    if method is not None and method.needs_run and _value(cfg, "checkpoint") is None:
        raise WriteError(
            f"method={cfg.method} writes with a trained run: give checkpoint=<run folder> (or method=oracle, which needs none)"
        )
    text = cfg.character if cfg.character is not None else cfg.text
    if cfg.character is not None and len(str(cfg.character)) != 1:
        raise WriteError(f"character must be one character, got {cfg.character!r} (several: text=...)")
    results = write_text(
        None if text is None else str(text),
        strokes=cfg.strokes,
        method=cfg.method,
        checkpoint=_value(cfg, "checkpoint"),
        out_dir=cfg.out,
        control_rate_hz=cfg.control_rate_hz,
        speed_m_s=cfg.speed_m_s,
        duration_s=cfg.duration_s,
        profile=cfg.profile,
        lift_m=cfg.travel.lift_m,
        travel_speed_m_s=cfg.travel.speed_m_s,
        travel_profile=cfg.travel.profile,
        resolution=cfg.resolution,
        gif_fps=cfg.gif_fps,
        device=cfg.device,
        fallback=cfg.fallback,
        invert=cfg.invert,
        seed=cfg.seed,
    )
    return results if cfg.text is not None else results[0]


@hydra.main(config_path="conf", config_name="write", version_base="1.3")
def main(cfg: DictConfig):
    characters = any(cfg[k] is not None for k in CHARACTER_MODE)
    if not characters:  # a missing argument is named at once, before torch is imported
        needs = ("checkpoint", "image") if cfg.method == "policy" else ("image",)
        missing = [k for k in needs if OmegaConf.is_missing(cfg, k)]
        if missing:
            print(
                f"error: give {' and '.join(f'{k}=...' for k in missing)} (python write.py checkpoint=<run folder> image=<png>, "
                "or method=fit image=<png>), or character=<character> (see conf/write.yaml)",
                file=sys.stderr,
            )
            sys.exit(1)
        from calligraphy.core.image_file import ImageFileError, check_image_file

        try:
            check_image_file(cfg.image)
        except ImageFileError as e:
            print(f"error: {e}", file=sys.stderr)
            sys.exit(1)
    from calligraphy.writing.errors import WriteError
    from calligraphy.writing.stroke import write_stroke

    try:
        if characters:
            result = write_characters(cfg)
        else:
            result = write_stroke(
                None if OmegaConf.is_missing(cfg, "checkpoint") else cfg.checkpoint,
                cfg.image,
                stroke=cfg.stroke,
                out_dir=cfg.out,
                control_rate_hz=cfg.control_rate_hz,
                speed_m_s=cfg.speed_m_s,
                duration_s=cfg.duration_s,
                profile=cfg.profile,
                device=cfg.device,
                invert=cfg.invert,
                seed=cfg.seed,
                method=cfg.method,
            )
    except WriteError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(1)
    warning = result.get("warning") if isinstance(result, dict) else None  # a stroke's result; a character's has none
    if warning:
        print(f"warning: {warning}: written with the actor as it was then", file=sys.stderr)
    print(json.dumps(result, indent=1, ensure_ascii=False))
    return result


if __name__ == "__main__":
    sys.argv[1:] = quote_text_values(sys.argv[1:])
    main()
