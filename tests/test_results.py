"""report.py --results: RESULTS.md from run folders, the paper's tables beside ours, orderings and
verdicts computed from eval.json values set so that the right answer is known; the notes at their
places with their tables generated; and the committed RESULTS.md, rebuilt from the committed inputs."""

import json
import re
import shutil
from pathlib import Path

import pytest
import yaml
from test_report import report_main

from calligraphy.core.stats import mean_ci
from calligraphy.report import ReportError
from calligraphy.report.notes import read_notes
from calligraphy.report.orderings import compare, verdict
from calligraphy.report.paper_tables import STROKE_CLASSES, TABLE2, TABLE3
from calligraphy.report.results import rebuild_results, render_results
from calligraphy.report.tables import format_cell

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.xdist_group("report")  # with tests/test_report.py: conftest's report_run, trained once
METHODS = ["paper", "ablation_nonoise", "ablation_cosine_ddpg", "baseline_chao_gan", "conditional_reward"]
JITTER = (-0.1, 0.0, 0.1)  # seeds 0, 1, 2: tight intervals
# end stroke FID per method; Stroke 2 (l) reversed, Stroke 3 (h) our method and no-noise overlapping
FID = {
    "paper": 10.0,
    "ablation_nonoise": 20.0,
    "ablation_cosine_ddpg": 30.0,
    "baseline_chao_gan": 5.0,
    "conditional_reward": 15.0,
}
FID_L = {"paper": 30.0, "ablation_nonoise": 20.0, "ablation_cosine_ddpg": 10.0}
WIDE = {"paper": (8.0, 10.0, 12.0), "ablation_nonoise": (10.0, 12.0, 14.0)}  # 10 ± 4.97, 12 ± 4.97
START = {"paper": 50.0, "ablation_cosine_ddpg": 5.0}  # nonoise: start = end + 0.05; chao: no start actor
INCEPTION = {"paper": 40.0, "baseline_chao_gan": 50.0}  # only these two: Table 3 uses it, Table 2 cannot
IOU = {"paper": 0.6, "conditional_reward": 0.8}


def _fid(m, c, i):
    if c == "h" and m in WIDE:
        return WIDE[m][i]
    return (FID_L.get(m, FID[m]) if c == "l" else FID[m]) + JITTER[i]


@pytest.fixture(scope="module")
def sweep(tmp_path_factory, report_run):
    """5 methods x 3 seeds, copies of one tiny smoke run with config.yaml and eval.json edited."""
    top = tmp_path_factory.mktemp("results")
    src = report_run  # copied below, never changed
    sweep = top / "sweep"
    for k, m in enumerate(METHODS):
        for i in range(3):
            run = sweep / f"{3 * k + i}_{m}_seed={i}"
            shutil.copytree(src, run, ignore=shutil.ignore_patterns("checkpoint.pt"))
            cfg = (run / "config.yaml").read_text()
            cfg = re.sub(r"(?m)^experiment: .*$", f"experiment: {m}", cfg)
            (run / "config.yaml").write_text(re.sub(r"(?m)^seed: .*$", f"seed: {i}", cfg))
            ev = json.loads((run / "eval.json").read_text())
            for c, row in ev["end"].items():
                row["fid_stroke"] = _fid(m, c, i)
                if m in INCEPTION:
                    row["fid_inception"] = INCEPTION[m] + JITTER[i]
                    ev["floor"][c]["fid_inception"] = 1.0
            if m == "baseline_chao_gan":
                ev.pop("start"), ev.pop("fidelity_start")
            elif m in START:
                for row in ev["start"].values():
                    row["fid_stroke"] = START[m] + JITTER[i]
            elif m == "ablation_nonoise":
                for c, row in ev["start"].items():
                    row["fid_stroke"] = ev["end"][c]["fid_stroke"] + 0.05
            for row in ev["fidelity_end"].values():
                row["iou"] = IOU.get(m, 0.3) + JITTER[i] / 10
                row["waypoint_dist"] = 0.25 + JITTER[i] / 10
            (run / "eval.json").write_text(json.dumps(ev))
            s = json.loads((run / "summary.json").read_text())
            s["total_wall_s"] = 100.0
            (run / "summary.json").write_text(json.dumps(s))
            if (i, k) != (0, 0):
                (run / "written.pt").unlink()  # one grid is enough
    return sweep


@pytest.fixture(scope="module")
def results(sweep):
    repo = sweep.parent / "repo"
    (repo / "docs").mkdir(parents=True)
    notes = repo / "docs" / "results_notes"
    notes.mkdir()
    (notes / "discussion.md").write_text(
        "## Discussion\n\nThe lead's discussion: *no number typed here*.\n\n- a point\n"
    )
    (repo / "docs" / "measured.csv").write_text("class,elsewhere\nj,**1.5 ± 0.1**\nall,2.0\n")
    (notes / "learners.md").write_text(
        "## Elsewhere\n\nMeasured rows:\n\n<!-- table: csv docs/measured.csv align=lr -->\n\n"
        "Beside a report's metric:\n<!-- table: metric ../report_out/report.json fid_stroke + docs/measured.csv -->\n"
    )
    out = sweep.parent / "report_out"
    argv = [
        str(sweep),
        "--out",
        str(out),
        "--results",
        str(repo / "RESULTS.md"),
        "--machine",
        "test box, torch cpu",
        "--notes",
        str(notes),
    ]
    assert report_main(argv) == 0
    return {"md": (repo / "RESULTS.md").read_text(), "repo": repo, "out": out, "argv": argv}


def _section(md, start, end="\n## "):
    return md.split(start, 1)[1].split(end, 1)[0]


def _row(text, first):
    return next(line for line in text.splitlines() if line.startswith(f"| {first} |"))


def test_paper_numbers_are_the_papers():
    assert STROKE_CLASSES == tuple(yaml.safe_load((ROOT / "conf" / "data" / "default.yaml").read_text())["classes"])
    assert [TABLE2[m][0] for m in ("paper", "ablation_nonoise", "ablation_cosine_ddpg")] == [62.14, 64.80, 85.89]
    assert TABLE3["baseline_chao_gan"][0] == 59.62 and TABLE3["paper"] == TABLE2["paper"]
    assert TABLE2["ablation_cosine_ddpg"][5] == 94.39 and TABLE3["baseline_chao_gan"][5] == 57.77


def test_compare_and_verdict():
    a, b = mean_ci([9.9, 10.0, 10.1]), mean_ci([19.9, 20.0, 20.1])
    assert compare(a, b) == {"better": True, "overlap": False, "resolved": True}
    assert verdict(b, a, "lower") == "yes (intervals don't overlap)"  # start 20, end 10
    assert verdict(a, b, "lower") == "no: worse (intervals don't overlap)"
    assert verdict(b, a, "higher") == "no: worse (intervals don't overlap)"
    wide = mean_ci([0.0, 10.0, 20.0])
    assert compare(wide, a)["overlap"] and not compare(wide, a)["resolved"]
    assert verdict(b, wide, "lower").startswith("not resolved (intervals overlap; end better")
    assert verdict(mean_ci([]), a, "lower") == "– (no start value)"
    assert verdict(mean_ci([]), mean_ci([]), "lower") == "– (no start or end value)"
    assert verdict(mean_ci([3.0]), a, "lower").startswith("not resolved (n=1")


def test_header(results, sweep):
    md = results["md"]
    assert md.startswith("# Results\n")
    assert "Command: `python report.py RUNS_DIR --out " in md and "--machine 'test box, torch cpu'" in md
    assert str(sweep) not in md  # no folder of this machine
    assert "Machine: test box, torch cpu; device in the runs' summary.json: cpu" in md
    assert "Wall time: 1500 s in all" in md  # 15 runs x total_wall_s 100
    assert "paper (Our method): 3 runs, seeds 0, 1, 2" in md and "conditional_reward: 3 runs, seeds 0, 1, 2" in md
    assert "a reading" in md


def test_table2_beside_the_paper(results):
    t2 = _section(results["md"], "## Table 2")
    header = next(line for line in t2.splitlines() if line.startswith("| paper's row"))
    for lab in ("Our method", "No-noise method", "DDPG method"):
        assert (
            f"{lab}: paper" in header and f"{lab}: ours, Stroke-feature FID (3 seeds)" in header
        )  # no-noise has no Inception
    assert "floor (real vs real), Stroke-feature FID" in header
    row = _row(t2, "Stroke 1")
    for v in ("62.14", "64.80", "85.89"):
        assert f"| {v} |" in row
    assert "| j 横 |" in row and f"**{format_cell(mean_ci([9.9, 10.0, 10.1]), 3)}**" in row
    assert "`paper` also has an Inception FID, not every method here does" in t2


def test_table3_uses_inception(results):
    t3 = _section(results["md"], "## Table 3")
    header = next(line for line in t3.splitlines() if line.startswith("| paper's row"))
    assert (
        "GAN method: ours, Inception FID (3 seeds)" in header and "Our method: ours, Inception FID (3 seeds)" in header
    )
    row = _row(t3, "Stroke 1")
    assert "| 59.62 |" in row and "| 62.14 |" in row and "| 1.00 ± 0.00 |" in row  # the Inception floor
    s1 = next(line for line in t3.splitlines() if "**Stroke 1**" in line)
    assert "paper: GAN method 59.62 < Our method 62.14; here: Our method 40.00 < GAN method 50.00" in s1
    assert "**differs from the paper** (resolved: Our method before GAN method)" in s1


def test_orderings_computed(results):
    t2 = _section(results["md"], "## Table 2")
    line = {i: next(x for x in t2.splitlines() if f"**Stroke {i}**" in x) for i in range(1, 7)}
    assert "paper: Our method 62.14 < No-noise method 64.80 < DDPG method 85.89" in line[1]
    assert "here: Our method 10.00 < No-noise method 20.00 < DDPG method 30.00 — same order as the paper." in line[1]
    assert "Every pair resolved" in line[1]
    assert (
        "here: DDPG method 10.00 < No-noise method 20.00 < Our method 30.00 — **differs from the paper** (resolved:"
        in line[2]
    )
    assert "same order as the paper." in line[3] and "Not resolved at 3 seeds: Our method vs No-noise method" in line[3]
    assert "DDPG" not in line[3].split("Not resolved")[1]  # 30 ± 0.25 is apart from both
    assert "Same order as the paper in 5 of 6 strokes (1, 3, 4, 5, 6); differs in 1 (2)." in t2


def test_fidelity_table(results):
    f = _section(results["md"], "## Fidelity")
    header = next(line for line in f.splitlines() if line.startswith("| class |"))
    for m in (
        "paper (Our method)",
        "ablation_nonoise (No-noise method)",
        "ablation_cosine_ddpg (DDPG method)",
        "baseline_chao_gan (GAN method)",
        "conditional_reward",
    ):
        assert f"{m}, 3 seeds" in header
    assert header.rstrip(" |").endswith("oracle waypoints | fit (per-image gradient descent)")
    ev = json.loads(next(results["out"].parent.glob("sweep/0_*/eval.json")).read_text())
    iou, fit = ev["fidelity_oracle"]["all"]["iou"], ev["fidelity_fit"]["all"]["iou"]
    row = _row(f, "all")
    assert f"**{format_cell(mean_ci([0.79, 0.8, 0.81]), 3)}**" in row
    assert row.endswith(f"| {format_cell(mean_ci([iou] * 15))} | {format_cell(mean_ci([fit] * 15))} |")
    assert "Waypoint distance to the oracle" in f


def test_start_vs_end_verdicts(results):
    s = _section(results["md"], "## Start vs end")
    assert "paper (Our method): Stroke-feature FID yes (intervals don't overlap)" in s
    assert (
        "ablation_nonoise (No-noise method): Stroke-feature FID not resolved (intervals overlap; end better in mean)"
        in s
    )
    assert "ablation_cosine_ddpg (DDPG method): Stroke-feature FID no: worse (intervals don't overlap)" in s
    assert "baseline_chao_gan (GAN method): Stroke-feature FID – (no start value)" in s
    assert "paper (Our method): Stroke-feature FID yes (intervals don't overlap); Inception FID – (no start value)" in s
    assert (
        "conditional_reward: Stroke-feature FID no: worse (intervals don't overlap); Inception FID – (no start or end value)"
        in s
    )


def test_figures_links_and_notes(results):
    md, repo = results["md"], results["repo"]
    for rel in re.findall(r"\]\(([^)]+)\)", md):  # every link and image resolves from RESULTS.md's folder
        assert (repo / rel).is_file(), rel
    imgs = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert imgs == ["docs/results/grid_paper.png"]
    assert "[report.md](../report_out/report.md)" in md and "[report.html](../report_out/report.html)" in md
    assert md.rstrip().endswith("## Discussion\n\nThe lead's discussion: *no number typed here*.\n\n- a point")


def test_notes_tables_generated_at_their_place(results):
    md = results["md"]
    here = _section(md, "## Elsewhere\n")
    assert md.index("## Start vs end") < md.index("## Elsewhere") < md.index("## Full report and figures")
    assert "Measured rows:\n\n| class | elsewhere |\n| --- | ---: |\n| j | **1.5 ± 0.1** |\n| all | 2.0 |\n" in here
    header = next(line for line in here.splitlines() if line.startswith("| stroke class |"))
    assert (
        header
        == "| stroke class | " + " | ".join(f"{m} (3 seeds)" for m in METHODS) + " | floor (real vs real) | elsewhere |"
    )
    assert _row(here, "j 横").endswith("| **1.5 ± 0.1** |") and _row(here, "l 捺").endswith("| – |")
    assert "<!--" not in md


def test_rebuilt_from_its_data_alone(results, tmp_path):
    """Without the run folders, the page's data, the report.json and the notes give the same page."""
    page = results["repo"] / "RESULTS.md"
    data = json.loads((results["repo"] / "docs" / "results" / "results.json").read_text())
    assert data["notes"] == "docs/results_notes" and data["report"] == "../report_out/report.json"
    assert rebuild_results(page).read_text() == results["md"]
    assert report_main(["--results", str(page)]) == 0 and page.read_text() == results["md"]


def test_committed_results_md_is_generated():
    """RESULTS.md is a function of committed inputs: a hand edit, or a section the generator would
    lose, fails here.  To change the page, change its notes or data and run `python report.py
    --results RESULTS.md`."""
    data = json.loads((ROOT / "docs" / "results" / "results.json").read_text())
    expected = render_results(data, ROOT, read_notes(ROOT / data["notes"]))
    assert (ROOT / "RESULTS.md").read_text() == expected
    assert "/work/" not in expected and "<!--" not in expected


def test_missing_notes_folder_is_an_error(sweep, tmp_path):
    assert report_main([str(sweep), "--results", str(tmp_path / "R.md"), "--notes", str(tmp_path / "none")]) == 2
    assert not (tmp_path / "R.md").exists()


def test_notes_that_lose_or_type_a_table_are_errors(tmp_path):
    (tmp_path / "discusion.md").write_text("a misspelt place\n")
    with pytest.raises(ReportError, match="name no place"):
        read_notes(tmp_path)
    (tmp_path / "discusion.md").unlink()
    (tmp_path / "discussion.md").write_text("typed:\n\n| a | b |\n| --- | --- |\n| 1 | 2 |\n")
    with pytest.raises(ReportError, match="holds a table"):
        read_notes(tmp_path)
