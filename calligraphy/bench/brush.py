"""``brush``: the writing speed and each stage's time of a fast-path write, for several launches of
the ink kernel (culling tile sizes, and blocks of several sizes: the same ink for all)."""

from __future__ import annotations

from dataclasses import replace

import torch

import envs.brush as brush_module
from calligraphy.bench.timing import check_device, emit, median_ms, random_actions, time_writes
from calligraphy.core.machine import describe
from envs import RobotWriter, WriterConfig, warp_bridge
from envs.brush import (
    _culling,
    block_sizes,
    capsule_inputs,
    ink_blocks,
    ink_inputs,
    ink_kernels,
    ink_launch,
    ink_launch_dim,
    stroke_inputs,
)
from envs.kernels.brush import CAPSULE_FIELDS
from envs.path import dense_path

__all__ = ["bench_brush", "parse_tiles", "stage_times"]


def _brush_calls(writer: RobotWriter, actions: torch.Tensor) -> dict:
    """The brush's stages of a fast-path write on ``actions`` as calls to time, on inputs made once:
    its inputs, capsules, tiles and ink (a launch in blocks computes its capsules itself and needs
    no tiles: those two are None)."""
    device, c = actions.device, writer.config
    size, brush = c.resolution, c.brush
    tip, _ = writer.tip_path(actions, None, False)
    path, bbox = stroke_inputs(tip, brush)
    b, s = path.shape[:2]
    k = ink_kernels(path.dtype, device)
    edge = float(brush.edge_px / size)
    caps = torch.empty((b, 2 * s - 1, CAPSULE_FIELDS), device=device, dtype=path.dtype)
    ink = torch.empty((b, size, size), device=device, dtype=path.dtype)
    no_arg = torch.empty((0, 0, 0), device=device, dtype=torch.int32)

    def capsules():
        warp_bridge.launch(
            k.brush_capsules, dim=(b, 2 * s - 1), inputs=capsule_inputs(k, path, brush, edge, caps), device=device
        )

    capsules()
    image = torch.empty_like(ink)
    blocks = ink_launch(brush, device, s, size, path.dtype) == "blocks"
    tiles = None if blocks else _culling(k, caps, s, brush.tile_px, size)
    no_caps = caps[:0, :0]

    def brush_ink():  # with the binarised image, as a write launches it
        if blocks:
            ink_blocks(path, bbox, brush, edge, ink, image, no_arg, no_caps)
        else:
            warp_bridge.launch(
                k.brush_ink,
                dim=ink_launch_dim(k, tiles),
                inputs=ink_inputs(k, caps, tiles, bbox, edge, ink, no_arg, image),
                device=device,
            )

    return {
        "brush_inputs": lambda: stroke_inputs(tip, brush),
        "brush_capsules": None if blocks else capsules,
        "brush_tiles": None if blocks else lambda: _culling(k, caps, s, brush.tile_px, size),
        "brush_ink": brush_ink,
    }


def _ops_tip_path(writer: RobotWriter, ops_arm, actions: torch.Tensor) -> None:
    """The op-by-op arm path (``ops_arm``: the writer's arm, unfused), which the fused kernel replaces on a GPU."""
    c = writer.config
    dense = dense_path(actions.reshape(actions.shape[0], c.n_waypoints, 3), c.samples_per_segment, c.interpolation)
    ops_arm.tip_path(dense, None, samples_per_waypoint=c.samples_per_segment, check=False)


def stage_times(writer: RobotWriter, actions: torch.Tensor, repeats: int = 10) -> dict:
    """Median milliseconds of each stage of a fast-path write, each run alone and synchronised: the tip
    path (spline, then IK and FK: one Warp kernel on a GPU, ``tip_path_ops`` the same op by op), the
    brush's inputs and its kernels (``brush_ink`` writes the binarised image too; a launch in blocks
    has neither ``brush_capsules`` nor ``brush_tiles``: its kernel computes the capsules)."""
    device = actions.device
    calls = _brush_calls(writer, actions)
    ops_arm = replace(writer.arm, fuse_on_gpu=False)
    return {
        "tip_path": median_ms(lambda: writer.tip_path(actions, None, False), device, repeats),
        "tip_path_ops": median_ms(lambda: _ops_tip_path(writer, ops_arm, actions), device, repeats),
        **{name: 0.0 if fn is None else median_ms(fn, device, repeats) for name, fn in calls.items()},
        "write": median_ms(lambda: writer.write(actions, check=False), device, repeats),
    }


def parse_tiles(text: str) -> list[tuple[int, int]]:
    """ "8x8,4x4,32x2,0" -> [(8, 8), (4, 4), (32, 2), (0, 0)]."""
    out = []
    for item in text.split(","):
        w, _, h = item.partition("x")
        out.append((int(w), int(h or w)))
    return out


def _launches(text: str, groups: str, threads: str) -> list[dict]:
    """``--tiles`` items as brush settings: WxH a tiled launch, ``blocks`` a launch in blocks for each
    pixel group and threads per block asked for (0: the device's)."""
    out = []
    for item in text.split(","):
        if item == "blocks":
            out += [
                {"ink_launch": "blocks", "group": int(g), "threads": int(t)}
                for g in groups.split(",")
                for t in threads.split(",")
            ]
        else:
            out.append({"ink_launch": "tiles", "tile_px": parse_tiles(item)[0]})
    return out


def _launch_settings(launch: dict, base) -> dict:
    """The brush settings of one launch: tiles of a size, or blocks of a pixel group and threads (0: the device's)."""
    if launch["ink_launch"] != "blocks":
        return {"ink_launch": "tiles", "tile_px": launch.get("tile_px", base.brush.tile_px)}
    return {"ink_launch": "blocks", "block_group": launch["group"], "block_threads": launch["threads"]}


def _launch_row(brush, device: torch.device) -> dict:
    """The launch's own columns."""
    if brush.ink_launch != "blocks":
        return {"ink_launch": "tiles", "tile_px": list(brush.tile_px), "group": brush_module.PIXEL_GROUP[device.type]}
    group, threads = block_sizes(brush, device)
    return {"ink_launch": "blocks", "group": group, "block_threads": threads}


def bench_brush(args) -> None:
    device = check_device(args.device)
    machine = describe(device)
    for batch in [int(b) for b in args.batch.split(",")]:
        base = WriterConfig()
        actions = random_actions(batch, base.n_waypoints, device)
        for launch in _launches(args.tiles, args.block_group, args.block_threads):
            brush = replace(base.brush, **_launch_settings(launch, base))
            writer = RobotWriter(replace(base, brush=brush))
            row = {"bench": "brush", "device": str(device), "machine": machine, "batch": batch}
            row["resolution"] = base.resolution
            row.update(_launch_row(brush, device))
            row.update(
                strokes_per_s=round(time_writes(writer, actions, args.min_seconds), 1),
                stages_ms=stage_times(writer, actions),
            )
            emit(row, args.json)
