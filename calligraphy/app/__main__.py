"""python -m calligraphy.app [--host 127.0.0.1] [--port 7860] [--run RUN ...] [--time-limit 120] [key=value ...]

Serves the page on http://<host>:<port>/.  ``key=value`` are write.py's overrides (conf/write.yaml:
the time law, ``device=cpu``, ``resolution=256``, ``method=fit``: the method the page starts with, ...),
composed by Hydra as write.py composes them; what the page asks per request (the image, the
character, the text, the font, the stroke type, the method, the writer) is set on the page.
``--run`` offers a run folder as a writer beside the built-in one (any other can be typed in).
``--time-limit`` bounds each write's wall time: a write past it is stopped, and the page says so.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from calligraphy.app import worker
from calligraphy.app.settings import DEFAULT_TIME_LIMIT_S, TIME_LIMIT_FLAG, check_time_limit, write_config
from calligraphy.core.cli import one_line_errors
from calligraphy.core.run_files import check_run_folder

DEFAULT_PORT = 7860  # gradio's own default


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m calligraphy.app", description=__doc__.split("\n\n")[1])
    p.add_argument("--host", default="127.0.0.1", help="the address to serve on (0.0.0.0: every interface)")
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"the port (default {DEFAULT_PORT})")
    p.add_argument("--run", action="append", default=[], help="a run folder to offer as a writer (repeatable)")
    p.add_argument("--concurrency", type=int, default=1, help="writes at once (each in its own folder; default 1)")
    p.add_argument(
        TIME_LIMIT_FLAG,
        type=float,
        default=DEFAULT_TIME_LIMIT_S,
        metavar="SECONDS",
        help=f"the wall time one write may take; past it the write is stopped (default {DEFAULT_TIME_LIMIT_S:g} s)",
    )
    p.add_argument("overrides", nargs="*", help="write.py's key=value overrides (conf/write.yaml)")
    return p


@one_line_errors
def main(argv=None) -> int:
    args = parser().parse_args(argv)
    if not 0 < args.port < 65536:
        raise ValueError(f"--port must be 1..65535, got {args.port}")
    if args.concurrency < 1:
        raise ValueError(f"--concurrency must be >= 1, got {args.concurrency}")
    time_limit_s = check_time_limit(args.time_limit)
    base = write_config(args.overrides)
    # a mistyped --run answers now, not at the first write with it
    runs = [str(check_run_folder(r).resolve()) for r in args.run]
    worker.start_server()  # the writes' fork server imports torch and Warp while this process loads gradio
    # the page loads gradio, torch and Warp: a bad argument above answers in 1 s, before them
    from calligraphy.app.page import CSS, build_page  # noqa: PLC0415 (gradio, torch, Warp: 10 s on the 2-core CPU)
    from calligraphy.app.request import Requests  # noqa: PLC0415 (as build_page)

    with tempfile.TemporaryDirectory(prefix="calligraphy-page-") as root:  # every request's folder, gone at exit
        page = build_page(Requests(base, Path(root), time_limit_s), runs)
        page.queue(default_concurrency_limit=args.concurrency)
        try:
            page.launch(
                server_name=args.host,
                server_port=args.port,
                allowed_paths=[root],  # the writes' files, for the page to show and download
                ssr_mode=False,  # no Node.js server: the page is served by Python alone
                footer_links=[],
                css=CSS,
            )
        except OSError as e:  # the port taken, or the host not this machine's: gradio's words, one line
            raise ValueError(f"--host {args.host} --port {args.port}: {str(e).split('. ')[0]}") from None
        finally:
            worker.stop_all()  # no write left writing into the folders about to go
    return 0


if __name__ == "__main__":
    sys.exit(main())
