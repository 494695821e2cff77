"""Benchmarks: ``python -m calligraphy.bench writing|brush|ink-against|iteration|fid ... --json``.

Each line of output is one JSON object: what was measured, on what, and how fast.  Speed targets
are checked here, never in unit tests (BENCHMARKS.md records the results with their command).
One module per family: ``writing`` (strokes per second, forward and backward), ``brush`` (the ink
kernel's launches and each stage of a write), ``ink_against`` (the ink kernel against an earlier
commit's), ``iteration`` (a training iteration), ``fid`` (the FID's own time); ``timing`` holds
the clocks they share.
"""

from calligraphy.bench.timing import random_actions, time_backward, time_writes

__all__ = ["random_actions", "time_backward", "time_writes"]
