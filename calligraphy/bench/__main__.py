"""``python -m calligraphy.bench writing|brush|ink-against|iteration|fid|character ...``: the benchmarks' command
line (each benchmark family in its own module of the package)."""

from __future__ import annotations

import argparse
import sys

from calligraphy import bench
from calligraphy.bench.brush import bench_brush
from calligraphy.bench.ink_against import bench_ink_against
from calligraphy.bench.writing import bench_writing
from calligraphy.core.cli import one_line_errors


def _writing_parser(sub) -> None:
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


def _brush_parser(sub) -> None:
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


def _ink_against_parser(sub) -> None:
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


def _iteration_parser(sub) -> None:
    it = sub.add_parser("iteration", help="median time of one GAN and one actor-critic iteration")
    it.add_argument("--device", default="cpu")
    it.add_argument("--iterations", type=int, default=200)
    it.add_argument("--warmup", type=int, default=20)
    it.add_argument(
        "--experiments",
        default="",
        help="comma list of +experiment= names, each benched in turn (empty: the paper's protocol)",
    )
    it.add_argument(
        "--graphs",
        default="auto",
        help="comma list of algorithm.cuda_graph settings, e.g. auto,false: captured and uncaptured side by side",
    )
    it.add_argument("--json", action="store_true")
    it.add_argument("overrides", nargs="*", help="Hydra overrides, as for train.py")


def _fid_parser(sub) -> None:
    fid = sub.add_parser("fid", help="the FID's own time on feature sets of the evaluation's sizes")
    fid.add_argument("--n", default="120,600", help="comma list of samples per set")
    fid.add_argument("--dim", type=int, default=2048, help="feature dimensions (Inception: 2048; stroke features: 128)")
    fid.add_argument("--repeats", type=int, default=3)
    fid.add_argument("--json", action="store_true")


def _character_parser(sub) -> None:
    ch = sub.add_parser("character", help="seconds to write one character image (cut, plan, write), one at a time")
    ch.add_argument(
        "folder", help="a folder of character images named by their character (tests/data/font_characters/...)"
    )
    ch.add_argument("--method", default="refine", help="a stroke method that needs no run (refine, fit, oracle)")
    ch.add_argument("--limit", type=int, default=20, help="the first N images")
    ch.add_argument("--device", default="cpu")
    ch.add_argument("--json", action="store_true")


def _run(what: str, args) -> None:
    if what == "writing":
        bench_writing(args)
    elif what == "brush":
        bench_brush(args)
    elif what == "ink-against":
        bench_ink_against(args)
    elif what == "iteration":
        from calligraphy.bench.iteration import bench_iterations  # noqa: PLC0415 (the learners and Hydra's config: 3.5-4.2 s on the 2-core CPU; writing, brush and ink-against start without them)

        bench_iterations(args)
    elif what == "character":
        from calligraphy.bench.character import bench_character  # noqa: PLC0415 (the evaluation and the writer's methods: the other benchmarks start without them)

        bench_character(args)
    elif what == "fid":
        from calligraphy.bench.fid import bench_fid  # noqa: PLC0415 (torchmetrics and the evaluation's metrics: 3.3-3.6 s on the 2-core CPU; the other benchmarks start without them)

        bench_fid(args)


@one_line_errors
def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog="python -m calligraphy.bench", description=bench.__doc__)
    sub = parser.add_subparsers(dest="what", required=True)
    for add in (_writing_parser, _brush_parser, _ink_against_parser, _iteration_parser, _fid_parser, _character_parser):
        add(sub)
    args = parser.parse_args(argv)
    _run(args.what, args)


if __name__ == "__main__":
    sys.exit(main())
