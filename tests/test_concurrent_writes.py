"""The writing path a page calls, under load: 8 writes of different inputs at once on threads (as
gradio runs a page's handlers) give, file for file, what the same writes give one at a time, and each
out folder holds its own request's files alone.  The concurrent writes go first, so in a fresh worker
they are also the first to load the data, Warp and its kernels."""

import json
import shutil
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from calligraphy.writing.character_writer import write_character
from calligraphy.writing.stroke import write_stroke

STROKES = Path(__file__).parent / "data" / "procedural_strokes"
CHARACTERS = "永字八法"  # by the oracle: the data's strokes, each character its own folder
STROKE_IMAGES = ("j/00.png", "j/01.png", "k/00.png", "s/02.png")  # by a run's actor


def requests(run: Path, images: Path) -> list[tuple[str, dict]]:
    """(name, the write's arguments but out_dir): four characters and four stroke images."""
    out = [(c, {"character": c, "method": "oracle"}) for c in CHARACTERS]
    for rel in STROKE_IMAGES:
        image = images / rel.replace("/", "_")
        out.append((image.stem, {"run_dir": run, "image_path": image, "stroke": Path(rel).parent.name}))
    return out


def do(name: str, kwargs: dict, root: Path) -> dict:
    target = root / name
    if "character" in kwargs:
        return write_character(out_dir=target, **kwargs)
    return write_stroke(out_dir=target, device="cpu", **kwargs)


def files_of(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.fixture
def images(tmp_path):
    folder = tmp_path / "images"
    folder.mkdir()
    for rel in STROKE_IMAGES:
        shutil.copy(STROKES / rel, folder / rel.replace("/", "_"))
    return folder


def test_eight_writes_at_once_give_what_they_give_one_at_a_time(tiny_run, images, tmp_path):
    jobs = requests(tiny_run, images)
    together, alone = tmp_path / "together", tmp_path / "alone"
    with ThreadPoolExecutor(max_workers=len(jobs)) as pool:
        at_once = list(pool.map(lambda job: do(*job, together), jobs))
    in_turn = [do(name, kwargs, alone) for name, kwargs in jobs]
    assert sorted(p.name for p in together.iterdir()) == sorted(name for name, _ in jobs)  # no staging left
    for (name, kwargs), a, b in zip(jobs, at_once, in_turn):
        mine, theirs = files_of(together / name), files_of(alone / name)
        assert mine == theirs, (name, [k for k in mine if mine[k] != theirs.get(k)])
        assert {k: v for k, v in a.items() if k not in ("out_dir", "files")} == {
            k: v for k, v in b.items() if k not in ("out_dir", "files")
        }
        record = json.loads(mine["waypoints.json"])
        if "character" in kwargs:  # its own character, every stroke of it, and nothing of another request
            assert record["character"] == name and len(record["strokes"]) == a["strokes"]
            assert set(mine) == {"waypoints.json", "joints.csv", "preview.png", "writing.gif"}
        else:
            assert record["image"]["path"] == str(kwargs["image_path"].resolve())
            assert record["class"]["letter"] == kwargs["stroke"]
            assert set(mine) == {"waypoints.json", "joints.csv", "preview.png", "writing.gif"}
    assert len({files_of(together / name)["joints.csv"] for name, _ in jobs}) == len(jobs)  # 8 different writes
