"""``ink-against``: ``brush_ink`` of the working tree against the one committed at ``--rev``, in one
process on the same capsules and tile ranges: the same ink and arg-min (bit for bit), and each
one's median time."""

from __future__ import annotations

import importlib.util
import inspect
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import torch
import warp as wp

from calligraphy.bench.brush import parse_tiles
from calligraphy.bench.timing import check_device, emit, median_ms, random_actions, sync
from calligraphy.core.machine import describe
from envs import RobotWriter, WriterConfig, warp_bridge
from envs.brush import (
    BLOCK_GROUP,
    PIXEL_GROUP,
    _culling,
    capsule_boxes,
    capsule_inputs,
    ink_blocks,
    ink_launch_dim,
    stroke_inputs,
)
from envs.kernels.brush import CAPSULE_FIELDS, brush_kernels

__all__ = ["bench_ink_against"]

ROOT = Path(__file__).resolve().parents[2]


def _kernels_at(rev: str):
    """``envs/kernels/brush.py`` as committed at ``rev`` (``git show``), or the file ``rev`` names (a
    copy, where there is no git checkout), loaded as a module of its own."""
    if Path(rev).is_file():
        text = Path(rev).read_text()
    else:
        try:
            text = subprocess.run(
                ["git", "show", f"{rev}:envs/kernels/brush.py"], cwd=ROOT, check=True, capture_output=True, text=True
            ).stdout
        except (OSError, subprocess.CalledProcessError) as e:
            raise SystemExit(
                f"--rev {rev}: not a file, and git in {ROOT} cannot show envs/kernels/brush.py at that commit ({e})"
            ) from e
    path = Path(tempfile.mkdtemp()) / "brush_at_rev.py"
    path.write_text(text)
    spec = importlib.util.spec_from_file_location("brush_at_rev", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _kernel_pair(args, device: torch.device):
    """(the working tree's kernels, the revision's, the revision's pixel group)."""
    old_module = _kernels_at(args.rev)
    new = brush_kernels(wp.float32, args.group or PIXEL_GROUP[device.type])
    if "group" in inspect.signature(old_module.brush_kernels).parameters:
        old = old_module.brush_kernels(wp.float32, args.old_group or PIXEL_GROUP[device.type])
        return new, old, old.group
    # before the pixel group was a parameter: its module's constant (one pixel before that existed)
    return new, old_module.brush_kernels(wp.float32), getattr(old_module, "PIXEL_GROUP", 1)


@dataclass
class Strokes:
    """Random strokes' brush inputs and their capsules (made by the working tree's kernel)."""

    brush: object
    size: int
    path: torch.Tensor
    bbox: torch.Tensor
    edge: float
    caps: torch.Tensor


def _strokes(new, batch: int, device: torch.device) -> Strokes:
    base = WriterConfig()
    actions = random_actions(batch, base.n_waypoints, device)
    tip, _ = RobotWriter(base).tip_path(actions, None, False)
    brush, size = base.brush, base.resolution
    path, bbox = stroke_inputs(tip, brush)
    b, s = path.shape[:2]
    edge = float(brush.edge_px / size)
    caps = torch.empty((b, 2 * s - 1, CAPSULE_FIELDS), device=device, dtype=path.dtype)
    warp_bridge.launch(
        new.brush_capsules, dim=(b, 2 * s - 1), inputs=capsule_inputs(new, path, brush, edge, caps), device=device
    )
    return Strokes(brush, size, path, bbox, edge, caps)


def _inputs_of(k, st: Strokes, tiles, ink: torch.Tensor, out_arg: torch.Tensor) -> list:
    """A kernel's inputs by its own parameter names: a revision before the tile lists or the fused
    binary image takes fewer; an image of shape (0, 0, 0) is not written."""
    wrap = warp_bridge.as_warp
    tw, th = tiles.size
    named = {
        "caps": wrap(st.caps, k.capsule),
        "boxes": capsule_boxes(k, st.caps),
        "ranges": wrap(tiles.ranges, wp.vec4i),
        "lists": wrap(tiles.lists),
        "counts": wrap(tiles.counts),
        "tile_w": tw,
        "tile_h": th,
        "bbox": wrap(st.bbox),
        "edge": st.edge,
        "ink": wrap(ink),
        "image": wrap(ink.new_empty((0, 0, 0))),
        "arg": wrap(out_arg),
    }
    return [named[a.label] for a in k.brush_ink.adj.args]


def _compare_at(tile, kernels, st: Strokes, args, device: torch.device) -> dict:
    """Both kernels on the same capsules and tiles of size ``tile``: their times and whether they agree."""
    new, old, old_group = kernels
    b, s = st.path.shape[:2]
    tiles = _culling(new, st.caps, s, tile, st.size)
    bn, ny, nx = tiles.ranges.shape[:3]
    tw, th = tiles.size
    old_dim = (bn, ny * nx, th * -(-tw // old_group))
    ink = {k: torch.empty((b, st.size, st.size), device=device) for k in ("old", "new")}
    arg = {k: torch.empty((b, st.size, st.size), device=device, dtype=torch.int32) for k in ("old", "new")}
    no_arg = torch.empty((0, 0, 0), device=device, dtype=torch.int32)

    def launch(which, with_arg):
        k, dim = (old, old_dim) if which == "old" else (new, ink_launch_dim(new, tiles))
        out_arg = arg[which] if with_arg else no_arg
        if which == "new" and args.launch == "blocks":  # the working tree's kernel in blocks, no tiles
            empty = ink[which].new_empty((0, 0, 0))
            ink_blocks(st.path, st.bbox, st.brush, st.edge, ink[which], empty, out_arg, st.caps[:0, :0])
            return
        warp_bridge.launch(k.brush_ink, dim=dim, inputs=_inputs_of(k, st, tiles, ink[which], out_arg), device=device)

    times = {f"{w}_ms": median_ms(lambda w=w: launch(w, False), device, args.repeats) for w in ("old", "new")}
    for w in ("old", "new"):
        launch(w, True)
    sync(device)
    return {
        "bench": "ink_against",
        "device": str(device),
        "machine": describe(device),
        "batch": args.batch,
        "tile_px": list(tile),
        "rev": args.rev,
        "launch": args.launch,
        "group": BLOCK_GROUP[device.type] if args.launch == "blocks" else new.group,
        "old_group": old_group,
        **{k: round(v, 3) for k, v in times.items()},
        "same_ink": bool(torch.equal(ink["old"], ink["new"])),
        "same_image": bool(torch.equal(ink["old"] >= 0.5, ink["new"] >= 0.5)),
        "max_ink_difference": float((ink["old"] - ink["new"]).abs().max()),
        "same_arg_min": bool(torch.equal(arg["old"], arg["new"])),
    }


def bench_ink_against(args) -> None:
    """With ``--launch blocks`` the working tree's brush in blocks, which computes the same capsules
    itself (its time includes theirs) and needs no tiles."""
    device = check_device(args.device)
    warp_bridge.warp_module()
    kernels = _kernel_pair(args, device)
    st = _strokes(kernels[0], args.batch, device)
    for tile in parse_tiles(args.tiles):
        emit(_compare_at(tile, kernels, st, args, device), args.json)
