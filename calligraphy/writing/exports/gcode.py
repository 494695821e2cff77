"""writing.gcode: the strokes for a pen plotter or a Z-axis brush machine (G0/G1, absolute coordinates).

Per stroke: ``G0`` up to the safe height, ``G0`` across to above its first sample, ``G1`` down to it at
the plunge feed, then one ``G1`` per pen-down sample of the trajectory (the press into the paper, the
stroke, the rise out of it), each at the feed that covers it in the time law's time (the sample
interval; samples that do not move at the file's precision are merged into the next move, their time
with them, so a stroke takes its time law's time); then ``G0`` up again.  X and Y are the writing
area's (``origin_mm`` its bottom-left corner, +Y towards the character's top unless ``y_up`` is
false), Z is ``z_paper_mm`` less ``press_scale`` times the simulated press depth (0: a pen at the
paper), the safe height above the paper.  Only G0, G1, G20/G21, G90 and F: GRBL, Marlin and LinuxCNC
read them alike.
"""

from __future__ import annotations

import numpy as np

from calligraphy.config.export import GcodeExport
from calligraphy.writing.exports.source import BoardStroke, ExportSource, board_strokes

__all__ = ["DECIMALS", "writing_gcode"]

INCH_MM = 25.4
DECIMALS = {"mm": 3, "inch": 4}  # 1 micrometre, 2.5 micrometres
UNITS_CODE = {"mm": "G21", "inch": "G20"}
MIN_FEED = 0.1  # units / min: the slowest feed written (a time law's start from rest is slower still)


def machine_xyz(s: BoardStroke, cfg: GcodeExport) -> np.ndarray:
    """(n, 3) the stroke's samples in machine millimetres."""
    xy = s.xy_mm
    y = s.side_mm - xy[:, 1] if cfg.y_up else xy[:, 1]
    z = cfg.z_paper_mm - cfg.press_scale * s.depth_mm
    return np.stack([cfg.origin_mm[0] + xy[:, 0], cfg.origin_mm[1] + y, z], axis=1)


def stroke_moves(s: BoardStroke, cfg: GcodeExport, scale: float) -> tuple[list[str], int]:
    """The stroke's G1 lines after its first sample and how many were slowed to ``feed_max_mm_min``."""
    decimals = DECIMALS[cfg.units]
    pts = np.round(machine_xyz(s, cfg) * scale, decimals) + 0.0  # + 0.0: no "-0.000" in the file
    moves, last, since = [], 0, 0.0  # (sample, length, seconds) of each move written
    for i in range(1, len(pts)):
        since += float(s.t[i] - s.t[i - 1])
        step = float(np.linalg.norm(pts[i] - pts[last]))
        if step > 0.0:  # a sample that does not move at the file's precision gives its time to the next
            moves.append([i, step, since])
            last, since = i, 0.0
    if moves:
        moves[-1][2] += since  # the brush's last creep below the precision: the last move's, so no time is lost
    feed_max = cfg.feed_max_mm_min * scale
    lines, slowed = [], 0
    for i, step, seconds in moves:
        feed = step / seconds * 60.0
        if feed > feed_max:
            feed, slowed = feed_max, slowed + 1
        x, y, z = (f"{v:.{decimals}f}" for v in pts[i])
        lines.append(f"G1 X{x} Y{y} Z{z} F{max(feed, MIN_FEED):.1f}")
    return lines, slowed


def writing_gcode(written: ExportSource, cfg: GcodeExport) -> bytes:
    """writing.gcode's bytes (see the module's docstring)."""
    strokes = board_strokes(written)
    scale = 1.0 if cfg.units == "mm" else 1.0 / INCH_MM
    d = DECIMALS[cfg.units]
    safe = f"{(cfg.z_paper_mm + cfg.safe_height_mm) * scale:.{d}f}"
    body, slowed = [], 0
    for s in strokes:
        first = np.round(machine_xyz(s, cfg)[0] * scale, d) + 0.0
        moves, n = stroke_moves(s, cfg, scale)
        slowed += n
        body += [
            f"; stroke {s.order}" + (f" ({s.type})" if s.type is not None else ""),
            f"G0 Z{safe}",
            f"G0 X{first[0]:.{d}f} Y{first[1]:.{d}f}",
            f"G1 Z{first[2]:.{d}f} F{cfg.plunge_feed_mm_min * scale:.1f}",
            *moves,
        ]
    body.append(f"G0 Z{safe}")
    return ("\n".join(header(written, strokes, cfg, slowed) + body) + "\n").encode()


def header(written: ExportSource, strokes: list[BoardStroke], cfg: GcodeExport, slowed: int) -> list[str]:
    """The file's opening comments (what it writes, its frame, its feeds) and its modal settings."""
    law = written.law
    timing = f"{law.duration_s:g} s a stroke" if law.duration_s is not None else f"{law.speed_m_s:g} m/s mean"
    side = strokes[0].side_mm
    return [
        f"; {written.name}: {len(strokes)} strokes written by calligraphy-robot (write.py format=gcode)",
        f"; X, Y: the {side:g} x {side:g} mm writing area, its bottom-left corner at ({cfg.origin_mm[0]:g}, "
        f"{cfg.origin_mm[1]:g}) mm, +Y {'up' if cfg.y_up else 'down'} the character",
        f"; Z: the paper at {cfg.z_paper_mm:g} mm, travel {cfg.safe_height_mm:g} mm above it, "
        f"{cfg.press_scale:g} mm down per mm of the brush's press",
        f"; feeds: the time law ({law.profile}, {timing}), at most {cfg.feed_max_mm_min:g} mm/min: "
        f"{slowed} moves slowed to it",
        f"{UNITS_CODE[cfg.units]} ; {cfg.units}",
        "G90 ; absolute coordinates",
    ]
