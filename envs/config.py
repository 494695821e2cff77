"""The robot's settings: plain dataclasses, importable without torch, Warp or OpenCV.

``WriterConfig`` (with the arm's geometry, the board's frame, the servos, the brush and the camera) is
what ``envs.RobotWriter`` takes and what the ``robot`` config group holds: the training config's
schema for that group is this dataclass (``calligraphy/config/schema.py``), so the keys a run may set are
the keys the writer knows.  The modules that do the work (``arm``, ``brush``, ``camera``, ``writer``)
import their settings from here.
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass, field, fields
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import torch

SHAPES = ("teardrop", "disc")  # brush footprints
INK_LAUNCHES = ("auto", "tiles", "blocks")  # how the brush's ink kernel runs (BrushConfig.ink_launch)
PATHS = ("fast", "camera")  # writing paths
INTERPOLATIONS = ("catmull_rom", "linear")  # how the arm moves between waypoints (envs.path)
RENDERER_NAMES = ("warp", "torch")  # the Warp kernels, or the same ink field in plain torch


@dataclass
class ArmGeometry:
    """Lengths in metres, angles in degrees (limits as [low, high] for j1, j2, j3)."""

    shoulder_height: float = 0.10  # shoulder axis above the board
    upper_arm: float = 0.135
    forearm: float = 0.147
    tool_offset: float = 0.06  # wrist to brush axis, radially
    brush_length: float = 0.10  # wrist to the free brush tip, vertically
    j1_limits: tuple[float, float] = (-90.0, 90.0)
    j2_limits: tuple[float, float] = (-10.0, 90.0)  # shoulder elevation from the horizontal
    j3_limits: tuple[float, float] = (-155.0, -5.0)  # elbow, relative to the upper arm (elbow up < 0)
    j4: float = 0.0  # wrist, fixed while writing (section 3.4)
    max_joint_speed_deg_s: float = 320.0  # j1..j3, the Dobot Magician's rated joint speed; trajectories keep under it

    def __post_init__(self):
        for name in ("j1_limits", "j2_limits", "j3_limits"):
            low, high = getattr(self, name)
            if not low < high:
                raise ValueError(f"{name} must be (low, high) with low < high, got {(low, high)}")

    def limits(self, device=None) -> torch.Tensor:
        return limits_tensor(tuple(self.j1_limits), tuple(self.j2_limits), tuple(self.j3_limits), device or "cpu")


@functools.lru_cache(maxsize=32)
def limits_tensor(j1, j2, j3, device) -> torch.Tensor:
    """(3, 2) joint limits in radians: made once per device, as a host-to-device copy on every call
    would also break CUDA-graph capture."""
    import torch  # noqa: PLC0415 (torch: 2 s; the settings load without it, so a config is checked before it loads)

    return torch.tensor([j1, j2, j3], device=torch.device(device)).deg2rad()


@dataclass
class BoardFrame:
    """Where the writing area lies in the arm's base frame.

    Action (x, y) in [0, 1] are image coordinates of the area (x to the right, y down, as the camera
    sees it); the camera looks down with image "up" pointing away from the robot (+X of the base).
    z in [0, 1] is the press depth as a fraction of ``press_max`` below the board surface.
    """

    centre: tuple[float, float] = (0.22, 0.0)  # metres in the base frame
    side: float = 0.06  # metres: the square writing area the camera crops
    press_max: float = 0.02  # metres of press at z = 1

    def __post_init__(self):
        for name in ("side", "press_max"):
            value = getattr(self, name)
            if not value > 0:
                raise ValueError(f"BoardFrame.{name} must be > 0 metres, got {value!r}")

    def to_base(self, uvz: torch.Tensor) -> torch.Tensor:
        import torch  # noqa: PLC0415 (torch: 2 s; the settings load without it, so a config is checked before it loads)

        u, v, z = uvz.unbind(-1)
        x = self.centre[0] + (0.5 - v) * self.side
        y = self.centre[1] - (u - 0.5) * self.side
        return torch.stack([x, y, -z * self.press_max], dim=-1)

    def from_base(self, xyz: torch.Tensor) -> torch.Tensor:
        import torch  # noqa: PLC0415 (as in to_base)

        x, y, zz = xyz.unbind(-1)
        v = 0.5 - (x - self.centre[0]) / self.side
        u = 0.5 - (y - self.centre[1]) / self.side
        return torch.stack([u, v, -zz / self.press_max], dim=-1)


@dataclass
class ServoModel:
    """Joint-level imperfections of a hobby arm (both off by default)."""

    noise_deg: float = 0.0  # Gaussian noise per commanded sample
    backlash_deg: float = 0.0  # dead band: the joint stays until the command moves this far away


@dataclass
class BrushConfig:
    """Width law and footprint, in units of the writing area's side (1 = the whole image).

    radius = r_min + (r_max - r_min) * z, z the press depth in [0, 1]: linear in press as measured on
    real brushes (width about 0.6 to 1.2 times the press depth).  ``r_min``/``r_max`` are calibrated
    against the data set (``python -m calligraphy.tools.oracle``); see conf/robot/default.yaml.
    """

    r_min: float = 0.012
    r_max: float = 0.2
    shape: str = "teardrop"
    tail_length: float = 1.25  # tail length / radius (calibrated, conf/robot/default.yaml)
    tail_tip: float = 0.0  # tail tip radius / radius
    edge_px: float = 1.0  # soft-edge width in output pixels
    # how the ink kernel runs: "blocks" (a thread block per stroke, its capsules in shared memory, culled
    # per warp cell), "tiles" (three kernels: capsules, per-tile capsule lists of tile_px, ink), "auto"
    # (the device's faster: blocks on a CPU and on a GPU, envs.brush.AUTO_LAUNCH).  The same ink either way.
    ink_launch: str = "auto"
    # for ink_launch=tiles: culling tiles, (width, height) in pixels; (0, 0): every pixel tests every
    # capsule (the full loop).  The ink is the same either way (BENCHMARKS.md, "The brush kernel").
    tile_px: tuple = (4, 4)
    # for ink_launch=blocks: pixels a thread and threads a stroke's block (a GPU's; a CPU runs one lane a
    # block); 0: the device's default (envs.brush.BLOCK_GROUP, BLOCK_THREADS)
    block_group: int = 0
    block_threads: int = 0

    def __post_init__(self):
        if self.shape not in SHAPES:
            raise ValueError(f"unknown brush shape {self.shape!r}; expected one of {SHAPES}")
        if self.ink_launch not in INK_LAUNCHES:
            raise ValueError(f"unknown brush ink_launch {self.ink_launch!r}; expected one of {INK_LAUNCHES}")
        tile = (self.tile_px, self.tile_px) if isinstance(self.tile_px, int) else tuple(int(t) for t in self.tile_px)
        if len(tile) != 2 or min(tile) < 0 or (0 in tile and tile != (0, 0)):
            raise ValueError(
                f"brush tile_px must be (width, height) in pixels, both > 0, or (0, 0) for no tiles; got {self.tile_px!r}"
            )
        self.tile_px = tile
        if int(self.block_group) != self.block_group or self.block_group < 0 or self.block_threads < 0:
            raise ValueError(
                f"brush block_group and block_threads must be integers >= 0 (0: the device's), "
                f"got {self.block_group!r}, {self.block_threads!r}"
            )
        if not 0 <= self.r_min < self.r_max:
            raise ValueError(f"brush needs 0 <= r_min < r_max, got r_min={self.r_min}, r_max={self.r_max}")

    def radius(self, z: torch.Tensor) -> torch.Tensor:
        return self.r_min + (self.r_max - self.r_min) * z

    def press_for_radius(self, r: torch.Tensor) -> torch.Tensor:
        """The inverse width law (oracle waypoints), clipped to the press range."""
        return ((r - self.r_min) / (self.r_max - self.r_min)).clamp(0.0, 1.0)

    @property
    def tail(self) -> float:
        return self.tail_length if self.shape == "teardrop" else 0.0


@dataclass
class CameraConfig:
    board_resolution: int = 256  # pixels across the writing area in the board render
    board_margin: float = 0.125  # blank board round the writing area, as a fraction of its side
    project: bool = True  # render into a full camera frame (homography, light, noise)
    frame_size: tuple[int, int] = (1920, 1080)  # width, height (the paper's camera)
    # where the writing area's corners (top-left, top-right, bottom-right, bottom-left) land in the frame:
    # a camera above the board, slightly tilted
    area_corners: tuple = ((700.0, 260.0), (1230.0, 275.0), (1250.0, 820.0), (680.0, 800.0))
    paper: float = 0.9  # paper brightness
    ink: float = 0.1  # ink brightness
    light_gradient: float = 0.25  # brightness falls off by this fraction across the frame
    noise_std: float = 0.03  # Gaussian sensor noise (brightness units)
    threshold: float = 0.5  # binarisation level (brightness), midway between ink and paper


@dataclass
class WriterConfig:
    n_waypoints: int = 6  # i in the paper: the action is 3 * i numbers
    interpolation: str = "catmull_rom"  # or "linear" (straight segments)
    samples_per_segment: int = 8  # dense path samples between consecutive waypoints
    resolution: int = 32  # the discriminator's input size
    path: str = "fast"  # "fast": render at `resolution`; "camera": board render -> frame -> OpenCV
    binarize: bool = True  # the paper's camera module binarises; False returns the soft ink (fast path)
    # gradients (actions.requires_grad): the binarised image is a step function, so they flow through the
    # soft ink (Written.ink); True gives Written.image the soft ink's gradient too (straight-through)
    straight_through: bool = False
    renderer: str = "warp"  # "warp" (the kernel) or "torch" (the same ink field in plain torch, slower)
    on_unreachable: str = "error"  # or "clamp" (clamp joints to their limits and flag the stroke)
    geometry: ArmGeometry = field(default_factory=ArmGeometry)
    board: BoardFrame = field(default_factory=BoardFrame)
    servo: ServoModel = field(default_factory=ServoModel)
    brush: BrushConfig = field(default_factory=BrushConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)

    @classmethod
    def from_dict(cls, d: dict) -> "WriterConfig":
        """Build from plain nested dicts (a resolved Hydra config); unknown keys are errors."""
        d = dict(d)
        parts = {
            "geometry": ArmGeometry,
            "board": BoardFrame,
            "servo": ServoModel,
            "brush": BrushConfig,
            "camera": CameraConfig,
        }
        for key, kind in parts.items():
            if key in d:
                d[key] = _dataclass_from(kind, d[key], key)
        return _dataclass_from(cls, d, "robot")

    def __post_init__(self):
        if self.path not in PATHS:
            raise ValueError(f"unknown writing path {self.path!r}; expected one of {PATHS}")
        if self.interpolation not in INTERPOLATIONS:
            raise ValueError(f"unknown interpolation {self.interpolation!r}; expected one of {INTERPOLATIONS}")
        if self.renderer not in RENDERER_NAMES:
            raise ValueError(f"unknown renderer {self.renderer!r}; expected one of {RENDERER_NAMES}")
        if self.n_waypoints < 2:
            raise ValueError("n_waypoints must be at least 2")

    def output_settings(self) -> dict:
        """Every setting that can change what is written: the config as a dict without the ones that only
        change speed (the brush's culling tiles and ink launch), for cache keys of results derived from the writing."""
        d = asdict(self)
        d["brush"].pop("tile_px")
        d["brush"].pop("ink_launch")
        return d

    @property
    def action_size(self) -> int:
        return 3 * self.n_waypoints


def _dataclass_from(kind, values, where: str):
    if isinstance(values, kind):
        return values
    known = {f.name: f for f in fields(kind)}
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise ValueError(f"unknown {where} setting(s) {unknown}; known: {sorted(known)}")
    # YAML gives lists where the dataclasses hold tuples
    return kind(**{k: tuple(map(_tuplify, v)) if isinstance(v, (list, tuple)) else v for k, v in values.items()})


def _tuplify(v):
    return tuple(v) if isinstance(v, (list, tuple)) else v
