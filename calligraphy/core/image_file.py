"""The checks of an image path that need no image library: light enough for an entry point to run
before torch loads, so a mistyped path is one error line at once (write.py), and the same checks
and words wherever an image file is read."""

from __future__ import annotations

from pathlib import Path

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp", ".pgm", ".pbm", ".ppm")


class ImageFileError(ValueError):
    """An image path that names no readable image file, with what is wrong."""


def check_image_file(path: str | Path) -> Path:
    """``path`` as a Path if it is an existing file with an image suffix, else ImageFileError."""
    path = Path(path)
    if not path.exists():
        raise ImageFileError(f"image not found: {path}")
    if not path.is_file():
        raise ImageFileError(f"image {path} is not a file")
    if path.suffix.lower() not in IMAGE_SUFFIXES:
        raise ImageFileError(f"image {path} is not an image file (expected one of {', '.join(IMAGE_SUFFIXES)})")
    return path
