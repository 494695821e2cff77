"""``python -m calligraphy.bench iteration``: every learner's iteration timed, captured and uncaptured
side by side in one run (on the CPU both run uncaptured, and each row says why)."""

import json
from argparse import Namespace

from calligraphy.bench.iteration import bench_iterations


def test_iteration_bench_times_every_learner_both_ways(capsys):
    args = Namespace(
        device="cpu",
        iterations=2,
        warmup=0,
        json=True,
        experiments=",pathwise,supervised,baseline_chao_gan",
        graphs="auto,false",
        overrides=["budget=smoke"],
    )
    bench_iterations(args)
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    seen = {(r["learner"], r["phase"], r["cuda_graph_setting"]) for r in rows}
    for learner in ("paper", "pathwise", "supervised", "chao_gan"):
        for graphs in ("auto", "false"):
            assert (learner, "actor_critic", graphs) in seen
    assert ("paper", "gan", "auto") in seen and ("supervised", "gan", "auto") not in seen  # no GAN to pre-train
    for r in rows:
        assert r["median_ms"] > 0 and r["iterations"] == 2
        assert r["cuda_graph"] == (
            "algorithm.cuda_graph=false" if r["cuda_graph_setting"] == "false" else "CUDA graphs need a CUDA device"
        )
