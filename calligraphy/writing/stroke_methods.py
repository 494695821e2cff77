"""Stroke methods: how each stroke of a character gets its waypoints in the character box.

One small interface: a method is built from a ``MethodContext`` (the writer config, and the run's
policy where it needs one: ``needs_run``) and its ``plan(strokes)`` returns a ``Plan``: (K, N, 3) waypoints in
action space of the character box, and per stroke which method wrote it and any notes (a width the
brush cannot give, a fallback).  A new method is a class with ``name``, ``needs_run`` and that
``plan``, and one line in ``STROKE_METHODS`` below; write.py and the character evaluation take it
by name from there.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import torch

from calligraphy.config.schema import CROP_MARGIN
from calligraphy.fit import FitConfig, fit_strokes
from calligraphy.writing.character import CharacterError, to_char_box
from envs import WriterConfig

__all__ = [
    "FALLBACKS",
    "STROKE_METHODS",
    "FitMethod",
    "MethodContext",
    "OracleMethod",
    "Plan",
    "PolicyMethod",
    "RUNLESS_WAYPOINTS",
    "make_stroke_method",
    "runless_writer",
    "resolve_press",
]

FALLBACKS = ("oracle", "error")

# Waypoints per stroke for the methods that need no run (fit, oracle, refine from an image's medians):
# a trained actor writes its robot's N (the paper's 6), but a fitted stroke may take more, and a font's
# strokes need them: on the first 50 characters of Noto Serif CJK SC at 128 px, refine from the registered
# medians gives character IoU 0.858 with 6 waypoints (30 steps) and 0.899 with 12 (60 steps), 0.5 and
# 1.0 s a character on the 2-core CPU (docs: RESULTS.md, "Whole characters of fonts").  write.py's
# ``waypoints=`` and eval's ``--waypoints`` take another.
RUNLESS_WAYPOINTS = 12


@dataclass
class MethodContext:
    writer: WriterConfig  # the robot that writes the character (its brush, its number of waypoints)
    policy: object = None  # a run's Policy (calligraphy.nets.policy.load_run_policy), for methods that need one
    fallback: str = "oracle"  # a stroke type the run was not trained on: written by the oracle, or an error
    device: str = "cpu"  # where a method that computes (fit) runs


@dataclass
class Plan:
    waypoints: torch.Tensor  # (K, N, 3) float32 in [0, 1]: u, v in the character box, z the press
    by: list[str]  # per stroke the method that wrote it
    notes: list[list[str]] = field(default_factory=list)  # per stroke, anything the user should know


class OracleMethod:
    """The data set's oracle: the median resampled to N waypoints, the press from the outline's width."""

    name = "oracle"
    needs_run = False

    def __init__(self, ctx: MethodContext):
        self.ctx = ctx

    def plan(self, strokes) -> Plan:
        b = self.ctx.writer.brush
        wps = strokes.oracle(self.ctx.writer.n_waypoints, b.r_min, b.r_max)
        return Plan(wps.float(), [self.name] * len(wps), [[] for _ in range(len(wps))])


def resolve_press(
    crop_waypoints: torch.Tensor, transforms: torch.Tensor, writer: WriterConfig
) -> tuple[torch.Tensor, torch.Tensor]:
    """Crop-frame waypoints -> the character box, the press re-solved through the width law.

    The brush radius the actor asked for in the crop frame, r' = r_min + (r_max - r_min) z', is
    r' / scale on the character's paper; the press there is the inverse width law at that radius.
    Returns the waypoints (K, N, 3) and per waypoint whether the width was outside the brush's range
    (the press clamped to [0, 1])."""
    b = writer.brush
    wps = to_char_box(crop_waypoints.double(), transforms)
    radius = b.radius(crop_waypoints[..., 2].double()) / transforms[:, None, 0]
    z = (radius - b.r_min) / (b.r_max - b.r_min)
    outside = (z < 0) | (z > 1)
    wps = torch.cat([wps[..., :2].clamp(0.0, 1.0), z.clamp(0.0, 1.0)[..., None]], dim=-1)
    return wps.float(), outside


def clamp_notes(outside: torch.Tensor) -> list[list[str]]:
    """Per stroke the note that its press was clamped at some waypoints (``resolve_press``'s flags), or none."""
    return [
        [
            f"width outside the brush's range at waypoints {', '.join(str(i) for i in o.nonzero()[:, 0].tolist())} (press clamped)"
        ]
        if bool(o.any())
        else []
        for o in outside
    ]


class PolicyMethod:
    """The run's actor: shown each stroke in the frame it was trained on (the crop frame by default),
    its waypoints mapped back to the character box and its press re-solved so the width on paper is
    the one it drew."""

    name = "policy"
    needs_run = True

    def __init__(self, ctx: MethodContext):
        if ctx.policy is None:
            raise CharacterError("method=policy needs a run: checkpoint=<run folder> (method=oracle needs none)")
        if ctx.fallback not in FALLBACKS:
            raise CharacterError(f"fallback must be one of {FALLBACKS}, got {ctx.fallback!r}")
        self.ctx = ctx

    def labels(self, types: list[str]) -> list[int | None]:
        """Per stroke its class index in the run, None where the run does not write that type."""
        policy = self.ctx.policy
        classes = policy.classes
        if not policy.conditional:
            return [0] * len(types)  # the networks ignore the label
        return [classes.index(k) if k in classes else None for k in types]

    def images(self, strokes) -> tuple[torch.Tensor, torch.Tensor]:
        """The strokes as the actor was trained to see them, and the map of that frame to the character box."""
        cfg = self.ctx.policy.cfg
        seen = int(cfg.robot.resolution)  # the actor's input size: the writing may be scored at another
        if cfg.data.normalisation == "char_box":  # trained in the character box: nothing to map
            return strokes.reference(seen)[:, None], torch.tensor([[1.0, 0.0, 0.0]]).double().repeat(
                len(strokes.types), 1
            )
        return strokes.crop(seen, float(cfg.data.margin))

    def plan(self, strokes) -> Plan:
        policy, writer = self.ctx.policy, self.ctx.writer
        types = strokes.types
        labels = self.labels(types)
        missing = [k for k, lab in enumerate(labels) if lab is None]
        if missing and (self.ctx.fallback == "error" or not strokes.has_oracle):
            k = missing[0]
            raise CharacterError(
                f"stroke {k + 1} of {strokes.chars[k]} is of type {types[k]}, which the run does not write (it writes "
                f"{', '.join(policy.classes)}): train with data=all_types"
                + (
                    ", or let the oracle write it (fallback=oracle)"
                    if strokes.has_oracle
                    else " (a stroke folder has no oracle to fall back on)"
                )
            )
        images, transforms = self.images(strokes)
        lab = torch.tensor([0 if v is None else v for v in labels])
        actions = policy(images, lab).float().cpu()
        crop = actions.reshape(len(types), writer.n_waypoints, 3)
        wps, outside = resolve_press(crop, transforms, writer)
        notes = clamp_notes(outside)
        by = [self.name] * len(types)
        if missing:
            oracle = OracleMethod(self.ctx).plan(strokes).waypoints
            for k in missing:
                wps[k] = oracle[k]
                by[k] = "oracle"
                notes[k] = [f"the run does not write type {types[k]}: written by the oracle (fallback=oracle)"]
        return Plan(wps, by, notes)


class FitMethod:
    """Waypoints fitted to each stroke's image by gradient descent through the differentiable writer
    (``calligraphy.fit``), in the crop frame (where the fitter works at the robot's resolution), mapped
    back to the character box with the press re-solved as for the policy.  Needs no run and no
    medians: it writes a user's stroke folder or SVG file as well as the built-in data."""

    name = "fit"
    needs_run = False
    margin = CROP_MARGIN  # the crop frame's margin: the data set's default
    resolution = 64  # the crop frame's pixels: a stroke spans up to the whole character box, so a fit at the
    # robot's 32 px would be coarser than the 64 and 128 px boxes it is written and judged in

    def __init__(self, ctx: MethodContext):
        self.ctx = ctx

    def plan(self, strokes) -> Plan:
        writer = replace(self.ctx.writer, resolution=max(self.resolution, self.ctx.writer.resolution))
        images, transforms = strokes.crop(writer.resolution, self.margin)
        try:
            fitted = fit_strokes(images, writer, FitConfig(), self.ctx.device)
        except ValueError as e:
            raise CharacterError(f"method=fit: {e}") from None
        crop = fitted.actions.reshape(len(strokes.types), writer.n_waypoints, 3)
        wps, outside = resolve_press(crop, transforms, writer)
        notes = clamp_notes(outside)
        return Plan(wps, [self.name] * len(wps), notes)


def to_crop(waypoints: torch.Tensor, transforms: torch.Tensor, writer: WriterConfig) -> torch.Tensor:
    """Character-box waypoints (K, N, 3) -> the crop frame of ``transforms`` (scale, du, dv), the press
    re-solved so the width on paper stays (``resolve_press``'s inverse)."""
    b = writer.brush
    s, d = transforms[:, None, :1], transforms[:, None, 1:3]
    uv = waypoints[..., :2].double() * s + d
    radius = b.radius(waypoints[..., 2].double()) * transforms[:, None, 0]
    z = ((radius - b.r_min) / (b.r_max - b.r_min)).clamp(0.0, 1.0)
    return torch.cat([uv.clamp(0.0, 1.0), z[..., None]], dim=-1).float()


class RefineMethod:
    """A trained writer's speed with the fitter's quality: the run's actor writes each stroke (as
    ``policy``), then a short descent through the differentiable writer refines those waypoints
    against the stroke's image (one start, ``steps`` Adam steps; never worse than the actor's).
    Without a run, the start is the oracle's (a character image's registered medians)."""

    name = "refine"
    needs_run = False
    steps = 60  # Adam steps: a few tens move a trained actor's stroke onto its target; 12 waypoints from the
    # registered medians need 60 (0.891 at 40, 0.899 at 60 on the Noto Serif set above)
    margin = CROP_MARGIN
    resolution = FitMethod.resolution

    def __init__(self, ctx: MethodContext):
        self.ctx = ctx

    def start(self, strokes) -> Plan:
        if self.ctx.policy is not None:
            return PolicyMethod(self.ctx).plan(strokes)
        if not strokes.has_oracle:
            raise CharacterError(
                "method=refine without a run starts from the oracle, and these strokes have none: give checkpoint=<run folder>"
            )
        return OracleMethod(self.ctx).plan(strokes)

    def plan(self, strokes) -> Plan:
        first = self.start(strokes)
        writer = replace(self.ctx.writer, resolution=max(self.resolution, self.ctx.writer.resolution))
        images, transforms = strokes.crop(writer.resolution, self.margin)
        starts = to_crop(first.waypoints, transforms, writer)
        try:
            fitted = fit_strokes(images, writer, FitConfig(steps=self.steps), self.ctx.device, starts=starts)
        except ValueError as e:
            raise CharacterError(f"method=refine: {e}") from None
        crop = fitted.actions.reshape(len(strokes.types), writer.n_waypoints, 3)
        wps, outside = resolve_press(crop, transforms, writer)
        notes = [
            n + (["width outside the brush's range (press clamped)"] if bool(o.any()) else [])
            for n, o in zip(first.notes, outside)
        ]
        return Plan(wps, [f"refine({by})" for by in first.by], notes)


# The registry of stroke methods: name -> class taking a MethodContext, with needs_run and plan(strokes) -> Plan.
STROKE_METHODS = {
    "oracle": OracleMethod,
    "policy": PolicyMethod,
    "fit": FitMethod,
    "refine": RefineMethod,
}


def runless_writer(waypoints: int | None = None) -> WriterConfig:
    """The default robot, writing ``waypoints`` a stroke (None: ``RUNLESS_WAYPOINTS``), for a method without a run."""
    n = RUNLESS_WAYPOINTS if waypoints is None else waypoints
    if isinstance(n, bool) or not isinstance(n, int) or n < 2:
        raise CharacterError(f"waypoints must be an integer >= 2 (a spline needs two points), got {waypoints!r}")
    return replace(WriterConfig(), n_waypoints=n)


def make_stroke_method(name: str, ctx: MethodContext):
    if name not in STROKE_METHODS:
        raise CharacterError(f"unknown stroke method {name!r}; expected one of {', '.join(STROKE_METHODS)}")
    return STROKE_METHODS[name](ctx)
