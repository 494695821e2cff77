"""A fuzz test of image inputs: the files of tests/image_fuzz.py (204, made here from a seed) through
the reader write.py image= and a page use (calligraphy/writing/image_input.py and core/image_file.py),
and a sample of them through ``python write.py image=``: each gives a stroke target or one ``error:``
line, never another exception, within the time and memory stated below (a hang or a decompression
bomb breaks them by orders of magnitude)."""

import re
import resource
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from image_fuzz import fuzz_images

from calligraphy.config.schema import CROP_MARGIN
from calligraphy.writing.errors import WriteError
from calligraphy.writing.image_input import preprocess_stroke, read_stroke_image

ROOT = Path(__file__).resolve().parents[1]
FILE_SECONDS = 10.0  # the most one file may take to read: the slowest here takes well under 1 s
MEMORY_MB = 400  # the most the 204 files may raise this process's peak memory: a bomb would take gigabytes
CLI_SECONDS = 120  # write.py with torch and Warp loaded and a run's actor: 5-15 s on the 2-core CPU
CLI_MEMORY_MB = 1000  # write.py's own peak: torch, Warp and the actor (a refusal from the header: 35 MB)


@pytest.fixture(scope="module")
def fuzzed(tmp_path_factory):
    return fuzz_images(tmp_path_factory.mktemp("fuzz"))


def read_as_write_does(path: Path) -> np.ndarray:
    """The image as write.py image= method=fit reads it: the file, then the stroke in the crop frame."""
    gray = read_stroke_image(path)
    target, _ = preprocess_stroke(gray, "crop", CROP_MARGIN, 32, "auto", where=f"image {path}")
    return target


def test_the_files_are_many_and_of_every_kind(fuzzed):
    kinds = Counter(kind for _, kind in fuzzed)
    assert len(fuzzed) >= 200 and len({p.name for p, _ in fuzzed}) == len(fuzzed)
    for kind in ("truncated", "wrong extension", "16-bit", "alpha", "palette", "CMYK", "degenerate size"):
        assert kinds[kind] >= 1, kind
    assert {"all ink", "all paper", "huge header", "bit flips", "no size"} <= set(kinds)


def test_every_file_reads_as_a_stroke_or_one_error_line(fuzzed, capfd):
    outcomes, slowest = Counter(), 0.0
    peak_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    for path, kind in fuzzed:
        start = time.perf_counter()
        try:
            target = read_as_write_does(path)
        except WriteError as e:
            message = str(e)
            assert "\n" not in message and str(path) in message, (path, message)
            outcomes[kind, "error"] += 1
        else:  # any other exception fails the test: a traceback, not an error line
            assert target.shape == (32, 32) and set(np.unique(target)) == {0.0, 1.0}, path
            outcomes[kind, "stroke"] += 1
        slowest = max(slowest, time.perf_counter() - start)
    assert slowest < FILE_SECONDS
    assert (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - peak_before) / 1024 < MEMORY_MB
    assert capfd.readouterr().err == ""  # the decoders' own complaints are inside the error lines
    # what each kind must give: sound strokes write, the hostile files never do
    assert outcomes["sound", "stroke"] >= 20 and outcomes["16-bit", "stroke"] == 3
    assert outcomes["CMYK", "stroke"] == 2 and outcomes["palette", "stroke"] == 2
    for kind in ("huge header", "no size", "not an image", "all ink", "all paper", "flat grey", "dust"):
        assert outcomes[kind, "stroke"] == 0, kind


def peak_of_write(image: Path, out: Path, run: Path) -> tuple[int, str, str, float]:
    """(exit code, stdout, stderr, peak MB) of ``python write.py checkpoint=RUN image=...`` in its own process."""
    script = (
        "import re, runpy, sys\nsys.argv = ['write.py', f'image={sys.argv[1]}', f'checkpoint={sys.argv[3]}', "
        "'stroke=j', 'device=cpu', f'out={sys.argv[2]}']\ncode = 0\n"
        "try:\n    runpy.run_path('write.py', run_name='__main__')\nexcept SystemExit as e:\n    code = e.code\n"
        "print('PEAK', code, re.search(r'VmHWM:\\s+(\\d+)', open('/proc/self/status').read()).group(1))"
    )
    res = subprocess.run(
        [sys.executable, "-c", script, str(image), str(out), str(run)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=CLI_SECONDS,
    )
    code, peak_kb = re.search(r"PEAK (\d+) (\d+)", res.stdout).groups()
    return int(code), res.stdout, res.stderr, int(peak_kb) / 1024


# a header refused before torch loads, a format with no size, a body cut short, bytes flipped that
# libjpeg complains of but decodes (written, its complaint silenced)
@pytest.mark.parametrize(
    "name, written",
    [
        ("promise_jpg_60000x60000.jpg", False),
        ("radiance.png", False),
        ("truncated_50.png", False),
        ("flipped_06.jpg", True),
    ],
)
def test_write_py_gives_a_written_stroke_or_one_error_line(fuzzed, tiny_run, tmp_path, name, written):
    (path,) = [p for p, _ in fuzzed if p.name.endswith(f"_{name}")]
    code, out, err, peak_mb = peak_of_write(path, tmp_path / "out", tiny_run)
    lines = [line for line in err.splitlines() if not line.startswith("Warp CUDA warning")]  # Warp, without a GPU
    assert peak_mb < CLI_MEMORY_MB and (code == 0) == written, err
    if written:
        assert not lines and (tmp_path / "out" / "waypoints.json").is_file(), err
    else:
        assert code == 1 and len(lines) == 1 and lines[0].startswith("error: image "), err
        assert not (tmp_path / "out").exists()
