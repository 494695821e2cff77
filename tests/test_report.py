"""report.py: the aggregation arithmetic, a report over tiny smoke runs, and the HTML as a browser sees it."""

import base64
import io
import json
import math
import re
import shutil
from html.parser import HTMLParser
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from PIL import Image, ImageStat

from calligraphy.report import ReportError, build_report, mean_ci
from calligraphy.report.browser import dump_dom
from calligraphy.report.runs import Run
from calligraphy.report.tables import aggregate, format_cell
from calligraphy.run.training import train

ROOT = Path(__file__).resolve().parents[1]
# smaller than the smoke budget still: the report needs files, not a trained actor (8 strokes per
# class is exactly one grid row); the CSV logger stays on for the curves
TINY = [
    "run.progress=false",
    "device=cpu",
    "run.images_every=0",
    "run.log_every=2",
    "algorithm.gan.pretrain_iterations=4",
    "algorithm.actor_critic.max_iterations=10",
    "eval.samples_per_class=8",
]
CLASSES = ["j", "l", "h", "s", "e", "k"]
# with tests/test_results.py on one worker: both copy conftest's report_run, the same run trained once
pytestmark = pytest.mark.xdist_group("report")


def report_main(argv) -> int:
    """report.py's main (a script at the top level, not a package module)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("report_cli", ROOT / "report.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.main(argv)


def tiny_run(folder: Path, seed: int) -> Path:
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=["+experiment=smoke", *TINY, f"seed={seed}"])
    train(cfg, folder)
    return folder


@pytest.fixture(scope="module")
def runs(tmp_path_factory, report_run):
    """A multirun-like folder: smoke seeds 0 and 1, and a second method "other" made from a copy of
    seed 1 (renamed in its config.yaml, worse FID, an Inception FID, no start actor, no written.pt,
    no CSV logs), so the bold "best", the "–" of what is missing and the notes are all exercised."""
    top = tmp_path_factory.mktemp("sweep")
    threads = torch.get_num_threads()
    # one thread: these nets are tiny, and on a shared 2-core machine two intra-op threads per
    # process oversubscribe it (measured: 19 s per run at load 7, 2.7 s with one thread)
    torch.set_num_threads(1)
    try:
        tiny_run(top / "1_seed=1", 1)
    finally:
        torch.set_num_threads(threads)
    shutil.copytree(report_run, top / "0_seed=0", ignore=shutil.ignore_patterns(".lock"))  # seed 0: shared
    other = top / "nested" / "2_other"
    shutil.copytree(top / "1_seed=1", other)
    cfg = (other / "config.yaml").read_text()
    (other / "config.yaml").write_text(re.sub(r"(?m)^experiment: .*$", "experiment: other", cfg))
    ev = json.loads((other / "eval.json").read_text())
    for part in ("start", "fidelity_start"):
        ev.pop(part, None)
    for row in ev["end"].values():
        row["fid_stroke"] = row["fid_stroke"] + 100.0
        row["fid_inception"] = 50.0  # as if only this run had been rescored with --inception
    (other / "eval.json").write_text(json.dumps(ev))
    (other / "written.pt").unlink()
    shutil.rmtree(other / "logs")
    (top / "unfinished").mkdir()
    (top / "unfinished" / "config.yaml").write_text("experiment: smoke\n")  # trained, never evaluated
    return top


@pytest.fixture(scope="module")
def report(runs):
    return build_report([runs])


# -- the arithmetic ------------------------------------------------------------------------------
def test_mean_ci_is_the_student_t_interval():
    s = mean_ci([1.0, 2.0, 3.0, 4.0])
    # std(ddof=1) = sqrt(5/3) = 1.29099; t_{0.975, 3} = 3.1824 (printed t tables); / sqrt(4)
    assert s["n"] == 4 and s["mean"] == pytest.approx(2.5)
    assert s["std"] == pytest.approx(math.sqrt(5 / 3))
    assert s["half_width"] == pytest.approx(3.1824 * math.sqrt(5 / 3) / 2, abs=1e-4)  # 2.0543, not 1.96's 1.265
    s = mean_ci([10.0, None, 12.0, float("nan"), 14.0])  # missing seeds are dropped, not zeros
    assert s["n"] == 3 and s["mean"] == pytest.approx(12.0)
    assert s["half_width"] == pytest.approx(4.3027 * 2.0 / math.sqrt(3), abs=1e-4)
    one = mean_ci([0.7])
    assert one["mean"] == 0.7 and one["half_width"] is None and format_cell(one) == "0.700 (n=1)"
    assert mean_ci([])["mean"] is None and format_cell(mean_ci([None])) == "–"


def _run(method, seed, fid, floor, start=None):
    ev = {
        "end": {c: {"fid_stroke": fid} for c in ["j", "all"]},
        "floor": {c: {"fid_stroke": floor} for c in ["j", "all"]},
    }
    if start is not None:
        ev["start"] = {c: {"fid_stroke": start} for c in ["j", "all"]}
    return Run(Path(f"/x/{method}{seed}"), {"experiment": method, "seed": seed}, ev)


def test_aggregate_cells_best_and_floor():
    by = {
        "a": [_run("a", s, v, 0.1 * s, start=50.0) for s, v in enumerate([1.0, 2.0, 3.0])],
        "b": [_run("b", 0, 5.0, 0.3)],
    }
    agg = aggregate(by, ["j", "all"])
    fid = agg["fid_stroke"]
    assert format_cell(fid["end"]["a"]["j"], 3) == "2.00 ± 2.48"  # 4.3027 / sqrt(3)
    assert format_cell(fid["end"]["b"]["j"], 1) == "5.00 (n=1)"
    assert fid["best"]["j"] == ["a"]  # lower FID wins
    assert fid["reference"]["j"]["mean"] == pytest.approx((0.0 + 0.1 + 0.2 + 0.3) / 4)  # floor: all runs
    assert fid["start"]["a"]["all"]["mean"] == 50.0 and fid["start"]["b"]["all"]["n"] == 0
    assert "fid_inception" not in agg and "iou" not in agg  # no run has them


# -- a report over run folders -------------------------------------------------------------------
def test_report_tables_and_files(runs, report):
    md = report["markdown"].read_text()
    assert report["markdown"].parent == runs / "report" and len(report["runs"]) == 3
    assert "smoke (2 seeds)" in md and "other (1 seed)" in md
    for c, name in [("j", "横"), ("l", "捺"), ("h", "竖提"), ("s", "撇"), ("e", "横撇/横钩"), ("k", "点")]:
        assert f"| {c} {name} |" in md
    assert "| all |" in md and "floor (real vs real)" in md and "Untrained actor (start" in md
    assert "unfinished" in md  # named as left out
    assert "No CSV scalars" in md and "other: no written.pt" in md
    inception = md.split("### Inception FID")[1].split("###")[0]  # smoke has none: "–", and nothing to beat
    assert "| all | – | 50.00 (n=1) | – |" in inception and "**" not in inception
    # every figure the Markdown names sits beside it
    for rel in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md):
        assert (report["out_dir"] / rel).is_file(), rel
    assert set(report["grids"]) == {"smoke"} and len(report["curves"]) == 4
    # report.json holds the numbers the tables show, read from the eval.json files
    data = json.loads(report["json"].read_text())
    vals = [
        json.loads((runs / f / "eval.json").read_text())["end"]["all"]["fid_stroke"] for f in ("0_seed=0", "1_seed=1")
    ]
    cell = data["metrics"]["fid_stroke"]["end"]["smoke"]["all"]
    assert cell["n"] == 2 and cell["mean"] == pytest.approx(sum(vals) / 2)
    assert data["metrics"]["fid_stroke"]["best"]["all"] == ["smoke"]  # "other" has FID + 100
    assert f"**{format_cell(cell, 2)}**" in md
    assert data["metrics"]["fid_stroke"]["start"]["other"]["all"]["n"] == 0
    assert data["methods"] == {"smoke": {"seeds": [0, 1], "n_runs": 2}, "other": {"seeds": [1], "n_runs": 1}}


class _Refs(HTMLParser):
    def __init__(self):
        super().__init__()
        self.imgs, self.refs, self.tags = [], [], []

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        for k, v in attrs:
            if k in ("src", "href", "srcset", "data", "poster") and v is not None:
                self.refs.append(v)
                if tag == "img" and k == "src":
                    self.imgs.append(v)


def _check_self_contained(html: str) -> int:
    p = _Refs()
    p.feed(html)
    assert p.imgs, "no images"
    assert all(r.startswith("data:") for r in p.refs), [r[:60] for r in p.refs if not r.startswith("data:")]
    assert "link" not in p.tags and "script" not in p.tags and "url(" not in html
    for src in p.imgs:  # each one decodes to a real picture
        head, payload = src.split(",", 1)
        assert head == "data:image/png;base64"
        img = Image.open(io.BytesIO(base64.b64decode(payload)))
        img.load()
        assert img.width > 50 and img.height > 50
    return len(p.imgs)


def test_html_is_one_self_contained_page(report):
    n = _check_self_contained(report["html"].read_text())
    assert n == 1 + 4  # the one grid and the four curves


def test_a_folder_without_runs_is_named(tmp_path, runs):
    (tmp_path / "empty").mkdir()
    with pytest.raises(ReportError, match=re.escape(str(tmp_path / "empty"))):
        build_report([runs, tmp_path / "empty"])
    assert report_main([str(tmp_path / "nowhere")]) == 1


def test_chromium_renders_it(chromium, request, tmp_path):
    report = request.getfixturevalue("report")  # after the browser check: no training runs for nothing
    shot = tmp_path / "shot.png"
    out = tmp_path / "again"
    assert (
        report_main(
            [str(report["out_dir"].parent), "--out", str(out), "--screenshot", str(shot), "--window", "1000,1400"]
        )
        == 0
    )
    img = Image.open(shot)
    assert img.size == (1000, 1400)
    assert ImageStat.Stat(img.convert("L")).stddev[0] > 10  # text and tables, not a blank page
    # the DOM after Chromium loaded it: still every image a data URI that decodes
    assert _check_self_contained(dump_dom(out / "report.html")) == 5
