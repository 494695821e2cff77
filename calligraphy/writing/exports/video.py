"""writing.mp4: a character's animation as H.264 video (imageio's ffmpeg plugin; the imageio-ffmpeg wheel
brings its own ffmpeg binary), beside writing.gif: its frames, or the same drawn at ``size_px``.

A video holds a long text's characters far smaller than a GIF and plays in any browser or player; the
finished character stays on screen ``HOLD_S`` (the GIF's last-frame hold), as repeated frames.
"""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np

from calligraphy.config.export import MACROBLOCK, Mp4Export
from calligraphy.writing.animation import HOLD_S, writing_frames
from calligraphy.writing.errors import WriteError
from calligraphy.writing.exports.source import ExportSource

__all__ = ["mp4_frames", "writing_mp4"]

CODEC = "libx264"  # H.264 in yuv420p (imageio-ffmpeg's default pixel format): what every player decodes


def mp4_frames(written: ExportSource, cfg: Mp4Export) -> list[np.ndarray]:
    """The video's frames: the animation's (``written.frames``) or drawn at ``cfg.size_px``, the last held."""
    if cfg.size_px is None:
        if written.frames is None:
            raise WriteError(
                "format=mp4 animates a character's writing: write a character (character=, text= or strokes=)"
            )
        frames = written.frames
    else:
        frames = writing_frames(written.traj, written.writer, cfg.size_px, written.fps)
    return list(frames) + [frames[-1]] * int(round(HOLD_S * written.fps))


def writing_mp4(written: ExportSource, cfg: Mp4Export) -> bytes:
    """writing.mp4's bytes at ``written.fps`` frames a second of arm time."""
    frames = np.stack(mp4_frames(written, cfg))
    try:
        return iio.imwrite(
            "<bytes>",
            frames,
            extension=".mp4",
            fps=written.fps,
            codec=CODEC,
            quality=cfg.quality,
            macro_block_size=MACROBLOCK,
        )
    except (OSError, RuntimeError) as e:  # the ffmpeg binary missing or failing: one line, nothing written
        raise WriteError(
            f"format=mp4: the video encoder failed ({str(e).splitlines()[0] if str(e) else type(e).__name__})"
        ) from None
