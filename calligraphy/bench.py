"""Benchmarks: ``python -m calligraphy.bench writing --device cpu|cuda --json``.

Each line of output is one JSON object: what was measured, on what, and how fast.  Speed targets
are checked here, never in unit tests (BENCHMARKS.md records the results with their command).
"""

from __future__ import annotations

import argparse
import inspect
import json
import sys
import time
from dataclasses import replace

import torch

from calligraphy.config.compose import compose_config
from calligraphy.core.cli import one_line_errors
from calligraphy.core.machine import describe
from envs import RobotWriter, WriterConfig


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def time_writes(writer: RobotWriter, actions: torch.Tensor, min_seconds: float, max_repeats: int = 50) -> float:
    """Strokes per second of ``writer.write`` on ``actions`` (after one warm-up call)."""
    device = actions.device
    writer.write(actions)  # compile kernels, warm caches
    _sync(device)
    repeats, start = 0, time.perf_counter()
    while True:
        writer.write(actions)
        repeats += 1
        _sync(device)
        elapsed = time.perf_counter() - start
        if elapsed >= min_seconds or repeats >= max_repeats:
            return repeats * actions.shape[0] / elapsed


def time_backward(writer: RobotWriter, actions: torch.Tensor, min_seconds: float, max_repeats: int = 50) -> float:
    """Strokes per second of a write and the backward pass of a loss on its soft ink to the actions."""
    device = actions.device
    weights = torch.rand((actions.shape[0], 1, writer.config.resolution, writer.config.resolution), device=device)

    def step():
        a = actions.detach().requires_grad_(True)
        (writer.write(a, check=False).ink * weights).sum().backward()

    step()
    _sync(device)
    repeats, start = 0, time.perf_counter()
    while True:
        step()
        repeats += 1
        _sync(device)
        elapsed = time.perf_counter() - start
        if elapsed >= min_seconds or repeats >= max_repeats:
            return repeats * actions.shape[0] / elapsed


def _times_ms(fn, device, repeats: int, warmup: int = 1) -> list[float]:
    """Sorted wall times in ms of ``repeats`` synchronised calls of ``fn``, after ``warmup`` untimed ones."""
    for _ in range(warmup):
        fn()
    _sync(device)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        _sync(device)
        times.append(1000 * (time.perf_counter() - start))
    return sorted(times)


def _median_ms(fn, device, repeats: int) -> float:
    import statistics

    return round(statistics.median(_times_ms(fn, device, repeats)), 3)


def stage_times(writer: RobotWriter, actions: torch.Tensor, repeats: int = 10) -> dict:
    """Median milliseconds of each stage of a fast-path write, each run alone and synchronised: the tip
    path (spline, then IK and FK: one Warp kernel on a GPU, ``tip_path_ops`` the same op by op), the
    brush's inputs and its kernels (``brush_ink`` writes the binarised image too; a launch in blocks
    has neither ``brush_capsules`` nor ``brush_tiles``: its kernel computes the capsules)."""
    from envs import warp_bridge
    from envs.brush import (
        _culling,
        capsule_inputs,
        ink_blocks,
        ink_inputs,
        ink_kernels,
        ink_launch,
        ink_launch_dim,
        stroke_inputs,
    )
    from envs.kernels.brush import CAPSULE_FIELDS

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
    blocks = (
        ink_launch(brush, device, s, size, path.dtype) == "blocks"
    )  # computes its capsules itself, and needs no tiles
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

    import envs.arm as arm

    def ops_tip_path():  # the op-by-op arm path, which the fused kernel replaces on a GPU
        arm.FUSED_ON_GPU = False
        try:
            writer.tip_path(actions, None, False)
        finally:
            arm.FUSED_ON_GPU = True

    return {
        "tip_path": _median_ms(lambda: writer.tip_path(actions, None, False), device, repeats),
        "tip_path_ops": _median_ms(ops_tip_path, device, repeats),
        "brush_inputs": _median_ms(lambda: stroke_inputs(tip, brush), device, repeats),
        "brush_capsules": 0.0 if blocks else _median_ms(capsules, device, repeats),
        "brush_tiles": 0.0
        if blocks
        else _median_ms(lambda: _culling(k, caps, s, brush.tile_px, size), device, repeats),
        "brush_ink": _median_ms(brush_ink, device, repeats),
        "write": _median_ms(lambda: writer.write(actions, check=False), device, repeats),
    }


def _tiles(text: str) -> list[tuple[int, int]]:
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
            out.append({"ink_launch": "tiles", "tile_px": _tiles(item)[0]})
    return out


def bench_brush(args) -> None:
    """The writing speed and each stage's time for several launches of the ink kernel: culling tile
    sizes, and blocks of several sizes (the same ink for all)."""
    import envs.brush as brush_module

    device = torch.device(args.device)
    if device.type == "cuda" and not torch.cuda.is_available():
        raise SystemExit("--device cuda asked for, but torch sees no CUDA device")
    machine = describe(device)
    defaults = dict(brush_module.BLOCK_GROUP), brush_module.BLOCK_THREADS
    for batch in [int(b) for b in args.batch.split(",")]:
        base = WriterConfig()
        actions = random_actions(batch, base.n_waypoints, device)
        for launch in _launches(args.tiles, args.block_group, args.block_threads):
            settings = {"ink_launch": launch["ink_launch"], "tile_px": launch.get("tile_px", base.brush.tile_px)}
            writer = RobotWriter(replace(base, brush=replace(base.brush, **settings)))
            row = {
                "bench": "brush",
                "device": str(device),
                "machine": machine,
                "batch": batch,
                "resolution": base.resolution,
            }
            if launch["ink_launch"] == "blocks":
                brush_module.BLOCK_GROUP[device.type] = launch["group"] or defaults[0][device.type]
                brush_module.BLOCK_THREADS = launch["threads"] or defaults[1]
                row.update(
                    ink_launch="blocks",
                    group=brush_module.BLOCK_GROUP[device.type],
                    block_threads=brush_module.BLOCK_THREADS,
                )
            else:
                row.update(
                    ink_launch="tiles", tile_px=list(settings["tile_px"]), group=brush_module.PIXEL_GROUP[device.type]
                )
            try:
                row.update(
                    strokes_per_s=round(time_writes(writer, actions, args.min_seconds), 1),
                    stages_ms=stage_times(writer, actions),
                )
            finally:
                brush_module.BLOCK_GROUP.update(defaults[0])
                brush_module.BLOCK_THREADS = defaults[1]
            print(json.dumps(row) if args.json else "  ".join(f"{k}={v}" for k, v in row.items()), flush=True)


def _kernels_at(rev: str):
    """``envs/kernels/brush.py`` as committed at ``rev`` (``git show``), or the file ``rev`` names (a
    copy, where there is no git checkout), loaded as a module of its own."""
    import importlib.util
    import subprocess
    import tempfile
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    if Path(rev).is_file():
        text = Path(rev).read_text()
    else:
        try:
            text = subprocess.run(
                ["git", "show", f"{rev}:envs/kernels/brush.py"], cwd=root, check=True, capture_output=True, text=True
            ).stdout
        except (OSError, subprocess.CalledProcessError) as e:
            raise SystemExit(
                f"--rev {rev}: not a file, and git in {root} cannot show envs/kernels/brush.py at that commit ({e})"
            )
    path = Path(tempfile.mkdtemp()) / "brush_at_rev.py"
    path.write_text(text)
    spec = importlib.util.spec_from_file_location("brush_at_rev", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def bench_ink_against(args) -> None:
    """``brush_ink`` of the working tree against the one committed at ``--rev``, in one process on the
    same capsules and tile ranges: the same ink and arg-min (bit for bit), and each one's median time.
    With ``--launch blocks`` the working tree's brush in blocks, which computes the same capsules itself
    (its time includes theirs) and needs no tiles."""
    import warp as wp

    from envs import warp_bridge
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

    device = torch.device(args.device)
    if device.type == "cuda" and not torch.cuda.is_available():
        raise SystemExit("--device cuda asked for, but torch sees no CUDA device")
    warp_bridge.warp_module()
    old_module = _kernels_at(args.rev)
    new = brush_kernels(wp.float32, args.group or PIXEL_GROUP[device.type])
    if "group" in inspect.signature(old_module.brush_kernels).parameters:
        old = old_module.brush_kernels(wp.float32, args.old_group or PIXEL_GROUP[device.type])
        old_group = old.group
    else:  # before the pixel group was a parameter: its module's constant (one pixel before that existed)
        old = old_module.brush_kernels(wp.float32)
        old_group = getattr(old_module, "PIXEL_GROUP", 1)
    base = WriterConfig()
    actions = random_actions(args.batch, base.n_waypoints, device)
    tip, _ = RobotWriter(base).tip_path(actions, None, False)
    brush, size = base.brush, base.resolution
    path, bbox = stroke_inputs(tip, brush)
    b, s = path.shape[:2]
    edge = float(brush.edge_px / size)
    caps = torch.empty((b, 2 * s - 1, CAPSULE_FIELDS), device=device, dtype=path.dtype)
    warp_bridge.launch(
        new.brush_capsules, dim=(b, 2 * s - 1), inputs=capsule_inputs(new, path, brush, edge, caps), device=device
    )
    no_arg = torch.empty((0, 0, 0), device=device, dtype=torch.int32)
    for tile in _tiles(args.tiles):
        tiles = _culling(new, caps, s, tile, size)
        bn, ny, nx = tiles.ranges.shape[:3]
        tw, th = tiles.size
        old_dim = (bn, ny * nx, th * -(-tw // old_group))
        ink = {k: torch.empty((b, size, size), device=device) for k in ("old", "new")}
        arg = {k: torch.empty((b, size, size), device=device, dtype=torch.int32) for k in ("old", "new")}

        def inputs_of(which, out_arg):
            # by the kernel's own parameter names: a revision before the tile lists or the fused binary
            # image takes fewer; an image of shape (0, 0, 0) is not written
            k, wrap = (new if which == "new" else old), warp_bridge.as_warp
            named = {
                "caps": wrap(caps, k.capsule),
                "boxes": capsule_boxes(k, caps),
                "ranges": wrap(tiles.ranges, wp.vec4i),
                "lists": wrap(tiles.lists),
                "counts": wrap(tiles.counts),
                "tile_w": tw,
                "tile_h": th,
                "bbox": wrap(bbox),
                "edge": edge,
                "ink": wrap(ink[which]),
                "image": wrap(ink[which].new_empty((0, 0, 0))),
                "arg": wrap(out_arg),
            }
            return [named[a.label] for a in k.brush_ink.adj.args]

        def launch(which, with_arg):
            k, dim = (old, old_dim) if which == "old" else (new, ink_launch_dim(new, tiles))
            out_arg = arg[which] if with_arg else no_arg
            if which == "new" and args.launch == "blocks":  # the working tree's kernel in blocks, no tiles
                ink_blocks(path, bbox, brush, edge, ink[which], ink[which].new_empty((0, 0, 0)), out_arg, caps[:0, :0])
                return
            warp_bridge.launch(k.brush_ink, dim=dim, inputs=inputs_of(which, out_arg), device=device)

        times = {f"{w}_ms": _median_ms(lambda w=w: launch(w, False), device, args.repeats) for w in ("old", "new")}
        for w in ("old", "new"):
            launch(w, True)
        _sync(device)
        row = {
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
        print(json.dumps(row) if args.json else "  ".join(f"{k}={v}" for k, v in row.items()), flush=True)


def random_actions(batch: int, n_waypoints: int, device, seed: int = 0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return torch.rand(batch, 3 * n_waypoints, generator=g).to(device)


def bench_writing(args) -> None:
    from envs.brush import ink_launch

    device = torch.device(args.device)
    if device.type == "cuda" and not torch.cuda.is_available():
        raise SystemExit("--device cuda asked for, but torch sees no CUDA device")
    defaults = {"cpu": {"fast": [256, 4096], "camera": [64]}, "cuda": {"fast": [4096, 65536], "camera": [64]}}[
        device.type
    ]
    machine = describe(device)
    paths = "fast" if args.backward else args.paths  # the camera path has no gradient (OpenCV)
    for path in paths.split(","):
        batches = [int(b) for b in args.batch.split(",")] if args.batch else defaults[path]
        for batch in batches:
            base = WriterConfig(path=path)
            actions = random_actions(batch, base.n_waypoints, device)
            warp_rate = time_writes(RobotWriter(base), actions, args.min_seconds)
            if args.backward:
                row = {
                    "bench": "writing_backward",
                    "device": str(device),
                    "machine": machine,
                    "batch": batch,
                    "resolution": base.resolution,
                    "forward_strokes_per_s": round(warp_rate, 1),
                    "forward_backward_strokes_per_s": round(
                        time_backward(RobotWriter(base), actions, args.min_seconds), 1
                    ),
                    "what": "write (spline, IK, Warp FK, Warp brush) + backward of a weighted sum of the soft ink to the actions",
                }
                print(json.dumps(row) if args.json else "  ".join(f"{k}={v}" for k, v in row.items()), flush=True)
                continue
            ref_batch = min(batch, args.reference_batch) if args.reference_batch else batch
            ref_rate = time_writes(RobotWriter(replace(base, renderer="torch")), actions[:ref_batch], args.min_seconds)
            row = {
                "bench": "writing",
                "device": str(device),
                "machine": machine,
                "path": path,
                "batch": batch,
                "resolution": base.resolution,
                "ink_launch": ink_launch(base.brush, device),
                "strokes_per_s": round(warp_rate, 1),
                "reference": "plain-torch renderer of the same brush",
                "reference_batch": ref_batch,
                "reference_strokes_per_s": round(ref_rate, 1),
                "speedup": round(warp_rate / ref_rate, 2),
            }
            print(json.dumps(row) if args.json else "  ".join(f"{k}={v}" for k, v in row.items()), flush=True)


def bench_iterations(args) -> None:
    """Median wall time of one training iteration of each phase (synchronised), at the config's batch."""
    import statistics

    from calligraphy.learners.progress import RunProgress
    from calligraphy.learners.registry import make_trainer

    device = torch.device(args.device)
    cfg = compose_config([f"device={args.device}", "logger=none", "run.progress=false", *args.overrides])
    trainer = make_trainer(cfg)
    progress = RunProgress()

    def gan_iteration():
        trainer.gan_iteration_step(progress)
        progress.gan_done()

    def ac_iteration():
        trainer.ac_iteration_step(progress)
        progress.ac_done()

    phases = {"gan": gan_iteration, "actor_critic": ac_iteration}
    for phase, fn in phases.items():
        if phase == "actor_critic":
            progress.start_actor_critic(trainer.nets["actor"].state_dict())
            trainer.cfg.algorithm.actor_critic.discriminator_every = 0  # time the per-iteration work alone
        times = _times_ms(fn, device, args.iterations, warmup=args.warmup)
        row = {
            "bench": "iteration",
            "phase": phase,
            "device": str(device),
            "machine": describe(device),
            "batch": int(cfg.algorithm.batch_size),
            "overrides": list(args.overrides),
            "median_ms": round(statistics.median(times), 3),
            "p10_ms": round(times[len(times) // 10], 3),
            "p90_ms": round(times[(9 * len(times)) // 10], 3),
            "iterations": args.iterations,
            "cuda_graph": trainer.graph_notes()["cuda_graph" if phase == "actor_critic" else "gan_cuda_graph"],
        }
        print(json.dumps(row) if args.json else "  ".join(f"{k}={v}" for k, v in row.items()), flush=True)


def bench_fid(args) -> None:
    """The FID of two random feature sets of each size: ours (the low-rank trace where a set has no more
    samples than dimensions) against torchmetrics' eigenvalues of the d x d S1 S2, and their difference."""
    import statistics
    import time

    from torchmetrics.image.fid import FrechetInceptionDistance

    from calligraphy.eval.metrics import Precomputed, fid_from_features

    def torchmetrics_fid(a, b):
        metric = FrechetInceptionDistance(feature=Precomputed(a.shape[1]))
        metric.set_dtype(torch.float64)
        metric.update(a, real=True)
        metric.update(b, real=False)
        return float(metric.compute())

    gen = torch.Generator().manual_seed(0)
    for n in (int(v) for v in args.n.split(",")):
        a = torch.randn(n, args.dim, generator=gen, dtype=torch.float64)
        b = torch.randn(n, args.dim, generator=gen, dtype=torch.float64) * 1.1 + 0.05
        row = {"bench": "fid", "machine": describe(torch.device("cpu")), "n": n, "dim": args.dim}
        for name, fn in (("ours", fid_from_features), ("torchmetrics", torchmetrics_fid)):
            times = []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                row[f"fid_{name}"] = fn(a, b)
                times.append(1000 * (time.perf_counter() - t0))
            row[f"{name}_ms"] = round(statistics.median(times), 2)
        row["relative_difference"] = abs(row["fid_ours"] - row["fid_torchmetrics"]) / row["fid_torchmetrics"]
        print(json.dumps(row) if args.json else "  ".join(f"{k}={v}" for k, v in row.items()), flush=True)


@one_line_errors
def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog="python -m calligraphy.bench", description=__doc__)
    sub = parser.add_subparsers(dest="what", required=True)
    w = sub.add_parser("writing", help="strokes per second of the robot writing module")
    w.add_argument("--device", default="cpu")
    w.add_argument("--paths", default="fast,camera", help="comma list of fast, camera")
    w.add_argument("--batch", default=None, help="comma list of batch sizes (default per device and path)")
    w.add_argument("--reference-batch", type=int, default=None, help="cap the torch reference's batch (memory)")
    w.add_argument("--min-seconds", type=float, default=2.0)
    w.add_argument("--json", action="store_true", help="one JSON object per line")
    w.add_argument(
        "--backward", action="store_true", help="forward + backward through the differentiable writer (fast path)"
    )
    br = sub.add_parser("brush", help="writing speed and per-stage times for several culling tile sizes")
    br.add_argument("--device", default="cpu")
    br.add_argument("--batch", default="4096", help="comma list of batch sizes")
    br.add_argument(
        "--tiles",
        default="blocks,0x0,8x8,4x4,32x2",
        help="comma list of WxH tiles (0x0: no tiles) and blocks (a thread block per stroke)",
    )
    br.add_argument("--block-group", default="0", help="for blocks: comma list of pixels per thread (0: the device's)")
    br.add_argument("--block-threads", default="0", help="for blocks: comma list of threads per block (0: the default)")
    br.add_argument("--min-seconds", type=float, default=2.0)
    br.add_argument("--json", action="store_true")
    ia = sub.add_parser("ink-against", help="brush_ink against an earlier commit's: same ink, and both times")
    ia.add_argument(
        "--rev", required=True, help="the commit whose envs/kernels/brush.py to load (git show), or a copy of that file"
    )
    ia.add_argument("--device", default="cpu")
    ia.add_argument("--batch", type=int, default=4096)
    ia.add_argument("--tiles", default="4x4,8x8,0x0", help="comma list of WxH tiles (0x0: no tiles)")
    ia.add_argument("--repeats", type=int, default=20)
    ia.add_argument(
        "--group",
        type=int,
        default=0,
        help="pixels per brush_ink thread of the working tree's tiled kernel (0: the device's)",
    )
    ia.add_argument(
        "--launch",
        choices=("tiles", "blocks"),
        default="tiles",
        help="the working tree's kernel in tiles (the same tiles as the old) or in blocks",
    )
    ia.add_argument(
        "--old-group", type=int, default=0, help="the same for the earlier kernel, where it takes one (0: the device's)"
    )
    ia.add_argument("--json", action="store_true")
    it = sub.add_parser("iteration", help="median time of one GAN and one actor-critic iteration")
    it.add_argument("--device", default="cpu")
    it.add_argument("--iterations", type=int, default=200)
    it.add_argument("--warmup", type=int, default=20)
    it.add_argument("--json", action="store_true")
    it.add_argument("overrides", nargs="*", help="Hydra overrides, as for train.py")
    fid = sub.add_parser("fid", help="the FID's own time on feature sets of the evaluation's sizes")
    fid.add_argument("--n", default="120,600", help="comma list of samples per set")
    fid.add_argument("--dim", type=int, default=2048, help="feature dimensions (Inception: 2048; stroke features: 128)")
    fid.add_argument("--repeats", type=int, default=3)
    fid.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    if args.what == "writing":
        bench_writing(args)
    elif args.what == "brush":
        bench_brush(args)
    elif args.what == "ink-against":
        bench_ink_against(args)
    elif args.what == "iteration":
        bench_iterations(args)
    elif args.what == "fid":
        bench_fid(args)


if __name__ == "__main__":
    sys.exit(main())
