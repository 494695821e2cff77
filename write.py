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

A stroke: ``waypoints.json``, ``joints.csv`` (joint angles at ``control_rate_hz``, with ``pen``),
``preview.png`` and ``writing.gif`` into ``out`` (default ``<image folder>/<image stem>_write/``).  A character: the
same four, for the whole character as one arm trajectory, into ``out``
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
import sys

import hydra
from omegaconf import DictConfig

from calligraphy.config.compose import quote_text_values
from calligraphy.writing.refusal import refusal, unknown_character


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
    from calligraphy.writing.from_config import warning_line, write  # noqa: PLC0415 (as WriteError)

    try:
        result = write(cfg)
    except WriteError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(1)
    warning = warning_line(result)
    if warning:
        print(warning, file=sys.stderr)
    print(json.dumps(result, indent=1, ensure_ascii=False))
    return result


if __name__ == "__main__":
    sys.argv[1:] = quote_text_values(sys.argv[1:])
    main()
