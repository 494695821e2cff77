"""The export formats (``format=csv,svg,gcode,ros2,mp4``): each one's file, what it holds, and its writer.

``export_files(exports, written)`` gives each asked format's file (name -> bytes) and the
warnings about them; the caller stages them with the write's other outputs, so an export that fails
leaves nothing behind.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from calligraphy.config.export import ExportConfig, parse_formats
from calligraphy.writing.errors import WriteError
from calligraphy.writing.exports.gcode import writing_gcode
from calligraphy.writing.exports.ros2 import ARG_MAX_BYTES, joint_trajectory_yaml
from calligraphy.writing.exports.source import ExportSource
from calligraphy.writing.exports.svg import strokes_svg
from calligraphy.writing.exports.video import writing_mp4
from calligraphy.writing.outputs import JOINTS, joints_csv

__all__ = ["FORMATS", "ExportFormat", "Exports", "export_files", "export_record", "formats_asked"]


@dataclass(frozen=True)
class ExportFormat:
    file: str
    what: str  # waypoints.json's line for the file
    make: Callable[[ExportSource, ExportConfig], bytes]


FORMATS = {
    "csv": ExportFormat(
        JOINTS,
        "joint angles (rad), brush tip (m, base frame) and pen state at the control rate",
        lambda w, _: joints_csv(w.traj),
    ),
    "svg": ExportFormat(
        "strokes.svg",
        "a <path> per stroke in mm on the writing area: filled outline layer, centre-line layer",
        lambda w, s: strokes_svg(w, s.svg),
    ),
    "gcode": ExportFormat(
        "writing.gcode",
        "G0 travel at the safe height, G1 writing with Z from the press depth, feeds from the time law",
        lambda w, s: writing_gcode(w, s.gcode),
    ),
    "ros2": ExportFormat(
        "joint_trajectory.yaml",
        "trajectory_msgs/msg/JointTrajectory as YAML for ros2 topic pub: names, positions, velocities, times",
        lambda w, s: joint_trajectory_yaml(w, s.ros2),
    ),
    "mp4": ExportFormat("writing.mp4", "the animation as H.264 video", lambda w, s: writing_mp4(w, s.mp4)),
}


@dataclass(frozen=True)
class Exports:
    """What a write exports: the formats, in order, and their settings."""

    formats: tuple[str, ...] = ("csv",)
    settings: ExportConfig = field(default_factory=ExportConfig)

    @classmethod
    def asked(cls, formats="csv", settings: ExportConfig | None = None) -> "Exports":
        """``formats`` as ``format=`` takes it (``"csv,svg"`` or a list), checked; ``settings`` None: the defaults."""
        return cls(formats_asked(formats), settings or ExportConfig())


def formats_asked(value) -> tuple[str, ...]:
    """``format=``'s value as format names, a WriteError naming an unknown one and the known ones."""
    try:
        return parse_formats(value)
    except ValueError as e:
        raise WriteError(str(e)) from None


def export_files(exports: Exports, written: ExportSource) -> tuple[dict[str, bytes], list[str]]:
    """(file name -> bytes of each format asked, warnings about them)."""
    settings = exports.settings
    files = {FORMATS[f].file: FORMATS[f].make(written, settings) for f in exports.formats}
    warnings = []
    ros2 = files.get(FORMATS["ros2"].file)
    if ros2 is not None and len(ros2) > ARG_MAX_BYTES:
        warnings.append(
            f"{FORMATS['ros2'].file} is {len(ros2) / 1024:.0f} KiB, over the {ARG_MAX_BYTES // 1024} KiB one "
            f'argument of ros2 topic pub "$(cat ...)" may hold on Linux: raise export.ros2.every (now {settings.ros2.every}) '
            "or load the file with rosidl_runtime_py.set_message_fields"
        )
    return files, warnings


def export_record(formats: tuple[str, ...]) -> dict[str, str]:
    """waypoints.json's ``exports``: each written file and what it holds."""
    return {FORMATS[f].file: FORMATS[f].what for f in formats}
