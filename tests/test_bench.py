"""``python -m calligraphy.bench iteration``: every learner's iteration timed, captured and uncaptured
side by side in one run (on the CPU both run uncaptured, and each row says why)."""

import json
from argparse import Namespace
from pathlib import Path

from calligraphy.bench.character import bench_character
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


def test_character_bench_writes_each_image_alone_and_says_how_long(capsys):
    folder = Path(__file__).resolve().parent / "data" / "font_characters" / "noto_sans_sc"
    bench_character(Namespace(folder=folder, method="oracle", limit=2, device="cpu", json=True))
    out = json.loads(capsys.readouterr().out)
    assert out["characters"] == 2 and out["method"] == "oracle" and 0 < out["median_s"] <= out["mean_s"] * 2
    assert 0.5 < out["iou"] <= 1  # the registered medians of two Noto Sans characters, as RESULTS.md's oracle row
