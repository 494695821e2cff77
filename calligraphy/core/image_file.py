"""The checks of an image path before anything decodes it: light enough for an entry point to run
before torch loads, so a mistyped path is one error line at once (write.py), and the same checks
and words wherever an image file is read.  The image's size is read from its header (Pillow opens a
file lazily, decoding nothing), so a small file that would decode to gigabytes is refused at once."""

from __future__ import annotations

import os
import struct
import tempfile
import threading
import warnings
from contextlib import contextmanager
from pathlib import Path

from PIL import Image, UnidentifiedImageError

# what an image may be: a 48-megapixel phone photo (8,000 x 6,000) passes; a decompression bomb does not
MAX_FILE_BYTES = 64 * 2**20
MAX_SIDE_PX = 16_384
MAX_PIXELS = 50_000_000

_WARNINGS_LOCK = threading.Lock()
_STDERR_LOCK = threading.Lock()

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp", ".pgm", ".pbm", ".ppm")


class ImageFileError(ValueError):
    """An image path that names no readable image file, with what is wrong."""


def check_image_file(
    path: str | Path, max_bytes: int = MAX_FILE_BYTES, max_side: int = MAX_SIDE_PX, max_pixels: int = MAX_PIXELS
) -> Path:
    """``path`` as a Path if it is an existing file with an image suffix within the limits, else ImageFileError."""
    path = Path(path)
    if not path.exists():
        raise ImageFileError(f"image not found: {path}")
    if not path.is_file():
        raise ImageFileError(f"image {path} is not a file")
    if path.suffix.lower() not in IMAGE_SUFFIXES:
        raise ImageFileError(f"image {path} is not an image file (expected one of {', '.join(IMAGE_SUFFIXES)})")
    check_image_size(path, max_bytes, max_side, max_pixels)
    return path


def check_image_size(
    path: Path, max_bytes: int = MAX_FILE_BYTES, max_side: int = MAX_SIDE_PX, max_pixels: int = MAX_PIXELS
) -> None:
    """The file's bytes and, from its header, its pixels within the limits above, else ImageFileError;
    a file whose header Pillow cannot read is refused too (its size unknown, it is never decoded)."""
    size = path.stat().st_size
    if size > max_bytes:
        raise ImageFileError(f"image {path} is {size:,} bytes, more than the {max_bytes:,} bytes an image may be")
    limits = f"an image may have at most {max_side:,} px a side and {max_pixels:,} pixels"
    try:
        # catch_warnings changes the process's filters while it runs: one thread at a time, or two
        # interleaved would leave the warning ignored for good
        with _WARNINGS_LOCK, warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)  # our limits are lower and said below
            with Image.open(path) as im:
                width, height = im.size
    except Image.DecompressionBombError as e:  # Pillow's own limit, far above ours: its words give the size
        raise ImageFileError(f"image {path} is too large ({e}): {limits}") from None
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError, struct.error) as e:
        # no size to check, so nothing is decoded: OpenCV reads formats Pillow does not (Radiance HDR,
        # say), whose header could promise any size
        raise ImageFileError(
            f"image {path} is not a readable image (its header names no size: {type(e).__name__}; "
            f"corrupt, or not a {path.suffix} file)"
        ) from None
    if max(width, height) > max_side or width * height > max_pixels:
        raise ImageFileError(f"image {path} is {width} x {height} px: {limits}")


@contextmanager
def decoder_messages():
    """While it runs, what the image libraries under OpenCV print on stderr (libpng's and libjpeg's
    complaints, OpenCV's own log) goes to a list it yields instead: a corrupt image is then one error
    line that quotes the decoder, not a screenful.  It swaps the process's file descriptor 2, so one
    thread at a time; another thread's stderr in those milliseconds lands in the list too."""
    found: list[str] = []
    with _STDERR_LOCK, tempfile.TemporaryFile() as sink:
        saved = os.dup(2)
        try:
            os.dup2(sink.fileno(), 2)
            yield found
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            found.extend(line.strip() for line in sink.read().decode(errors="replace").splitlines() if line.strip())
