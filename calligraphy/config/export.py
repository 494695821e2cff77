"""The settings of write.py's exports (``format=csv,svg,gcode,ros2,mp4``), importable without torch.

``conf/export/default.yaml`` holds the values with their comments and starts from ``ExportConfig``
as its schema (``calligraphy/config/schema.py`` registers it), so Hydra refuses a misspelt key or a
value of the wrong type; the dataclass defaults are the Python API's and equal the YAML's (a test
checks).  ``calligraphy.writing.exports`` writes the files.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

__all__ = ["FORMAT_NAMES", "ExportConfig", "GcodeExport", "Mp4Export", "Ros2Export", "SvgExport", "parse_formats"]

FORMAT_NAMES = ("csv", "svg", "gcode", "ros2", "mp4")  # calligraphy/writing/exports/formats.py writes each
GCODE_UNITS = ("mm", "inch")
MACROBLOCK = 16  # H.264 codes 16 x 16 pixel blocks: an MP4 side of a multiple of 16 is encoded unscaled
OUTLINE_PX = (64, 4096)  # the outline's tracing grid: below, a 60 mm area has 1 mm pixels; above, minutes of CPU


@dataclass
class SvgExport:
    outline: bool = True  # a filled <path> per stroke: the ink the simulated brush leaves, traced
    centre_line: bool = True  # a <path> per stroke along the brush centre, stroke-width its mean width
    outline_px: int = 512  # the grid across the writing area the outline is traced on (0.12 mm for 60 mm)

    def __post_init__(self):
        if not (self.outline or self.centre_line):
            raise ValueError("export.svg: outline and centre_line are both false: the SVG would hold no stroke")
        if not OUTLINE_PX[0] <= self.outline_px <= OUTLINE_PX[1]:
            raise ValueError(f"export.svg.outline_px must be in {list(OUTLINE_PX)}, got {self.outline_px!r}")


@dataclass
class GcodeExport:
    units: str = "mm"  # mm (G21) or inch (G20): the unit of every coordinate and feed in the file
    origin_mm: tuple[float, float] = (0.0, 0.0)  # machine X, Y of the writing area's bottom-left corner
    y_up: bool = True  # machine +Y towards the top of the character (most plotters); false: +Y down, as in the SVG
    z_paper_mm: float = 0.0  # machine Z where the brush tip (or pen) touches the paper
    safe_height_mm: float = 20.0  # travel height above the paper for G0 moves (the arm's travel.lift_m is 0.02 m)
    press_scale: float = 1.0  # machine Z down per mm of the simulated press depth; 0: a pen plotter (Z at the paper)
    plunge_feed_mm_min: float = 3000.0  # G1 feed from the safe height down to a stroke's start
    feed_max_mm_min: float = 6000.0  # the machine's fastest writing feed: faster moves of the time law are slowed to it

    def __post_init__(self):
        if self.units not in GCODE_UNITS:
            raise ValueError(f"export.gcode.units must be one of {', '.join(GCODE_UNITS)}, got {self.units!r}")
        if len(self.origin_mm) != 2:
            raise ValueError(f"export.gcode.origin_mm must be [x, y], got {list(self.origin_mm)}")
        for name in ("safe_height_mm", "plunge_feed_mm_min", "feed_max_mm_min"):
            if not getattr(self, name) > 0:
                raise ValueError(f"export.gcode.{name} must be > 0, got {getattr(self, name)!r}")
        if not self.press_scale >= 0:
            raise ValueError(f"export.gcode.press_scale must be >= 0 (0: a pen plotter), got {self.press_scale!r}")


@dataclass
class Ros2Export:
    # trajectory_msgs/JointTrajectory.joint_names: the names the arm's controller gives j1..j4
    joint_names: tuple[str, ...] = ("j1", "j2", "j3", "j4")
    frame_id: str = ""  # header.frame_id (the controller ignores it; stamp 0 means "start on receipt")
    lead_in_s: float = 2.0  # time_from_start of the first point: the controller's time to bring the arm there
    every: int = 1  # a point every this many joints.csv rows (and the last): >1 shortens the file

    def __post_init__(self):
        names = list(self.joint_names)
        if len(names) != 4 or len(set(names)) != 4 or not all(isinstance(n, str) and n for n in names):
            raise ValueError(f"export.ros2.joint_names must be 4 distinct names (j1..j4), got {names}")
        if not self.lead_in_s >= 0:
            raise ValueError(f"export.ros2.lead_in_s must be >= 0 seconds, got {self.lead_in_s!r}")
        if isinstance(self.every, bool) or int(self.every) != self.every or self.every < 1:
            raise ValueError(f"export.ros2.every must be an integer >= 1, got {self.every!r}")


@dataclass
class Mp4Export:
    # writing.mp4's frame side in pixels; null: writing.gif's own frames (192 px, drawn once for both); a
    # multiple of 16 draws its own (the brush render's time grows with the area: 384 px is ~4x the GIF's)
    size_px: Optional[int] = None
    quality: int = 8  # the encoder's quality, 0 (smallest file) to 10 (best), imageio's scale

    def __post_init__(self):
        if self.size_px is not None and (self.size_px % MACROBLOCK or not 64 <= self.size_px <= 2048):
            raise ValueError(
                f"export.mp4.size_px must be null or a multiple of {MACROBLOCK} in [64, 2048], got {self.size_px!r}"
            )
        if isinstance(self.quality, bool) or self.quality not in range(11):
            raise ValueError(f"export.mp4.quality must be an integer 0 to 10, got {self.quality!r}")


@dataclass
class ExportConfig:
    svg: SvgExport = field(default_factory=SvgExport)
    gcode: GcodeExport = field(default_factory=GcodeExport)
    ros2: Ros2Export = field(default_factory=Ros2Export)
    mp4: Mp4Export = field(default_factory=Mp4Export)


def parse_formats(value) -> tuple[str, ...]:
    """``format=``: a comma list (``csv,svg``) or a list (``[csv, svg]``) of FORMAT_NAMES -> the names in
    the order given, each once; a ValueError naming an unknown one and the known ones."""
    items = value.split(",") if isinstance(value, str) else list(value) if value is not None else []
    names = [str(v).strip().lower() for v in items]
    known = ", ".join(FORMAT_NAMES)
    if not names or not all(names):
        raise ValueError(f"format needs one or more of {known}, comma-separated (format=csv,svg), got {value!r}")
    unknown = [n for n in names if n not in FORMAT_NAMES]
    if unknown:
        raise ValueError(f"unknown format {unknown[0]!r}; known: {known}")
    return tuple(dict.fromkeys(names))
