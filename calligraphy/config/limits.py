"""What one write may ask for (write.py, and a page that serves strangers): every number a user gives
that a write allocates or computes in proportion to, bounded, each bound named in its refusal.  The
defaults are here, once; conf/write.yaml takes them as its ``limits`` group (registered below), a page
passes its own ``WriteLimits`` to ``write_stroke`` / ``write_text`` (calligraphy/writing/limits.py)."""

from __future__ import annotations

from dataclasses import dataclass, fields

from hydra.core.config_store import ConfigStore

from calligraphy.core.image_file import MAX_FILE_BYTES, MAX_PIXELS, MAX_SIDE_PX


@dataclass
class WriteLimits:
    # text=: characters of one write, each composed in memory before any is written (a sentence fits)
    max_characters: int = 64
    # strokes of one character: the data's most is 30 (爨); a stroke folder's files or an SVG file's paths
    max_strokes: int = 64
    # waypoints of one stroke: a run's robot.n_waypoints (the paper's 6); each is a spline segment of FINE_SAMPLES
    max_waypoints: int = 64
    # resolution=: the character box's pixels a side; every stroke is an image of that size (128 by default)
    max_resolution: int = 512  # the training checks' MAX_RESOLUTION too: fit and refine descend at this size
    # joints.csv's rows of one write (control_rate_hz x the arm's time, which speed_m_s and duration_s set):
    # 2,000 s at 100 Hz; about 100 bytes a row
    max_samples: int = 200_000
    # writing.gif's frames (gif_fps x the arm's time, at most one a control period): 150 s at 20 fps, each
    # frame 192 x 192 px rendered before the GIF is encoded
    max_gif_frames: int = 3_000
    # an SVG file of strokes= (one character's outlines are a few KB)
    max_svg_bytes: int = 4 * 2**20
    # an image file (image=, a stroke folder's images), checked from its header before it is decoded
    max_image_bytes: int = MAX_FILE_BYTES
    max_image_side_px: int = MAX_SIDE_PX
    max_image_pixels: int = MAX_PIXELS

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"limits.{f.name} must be an integer >= 1, got {value!r}")


def register() -> None:
    """``limits/default`` in Hydra's ConfigStore: conf/write.yaml's defaults name it (idempotent)."""
    ConfigStore.instance().store(group="limits", name="default", node=WriteLimits)
