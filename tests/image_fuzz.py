"""Image files of every kind a stranger may upload, made here from a seed (none is committed): sound
strokes in each format, and the broken, odd and hostile ones (truncated, wrong extension, 16-bit,
alpha, palette, CMYK, 1 px wide, all ink, all paper, a header promising far more than its body,
formats Pillow has no size for, bit flips).  ``fuzz_images(folder)`` writes them and returns
(path, kind) pairs; tests/test_image_fuzz.py reads each as write.py image= does."""

from __future__ import annotations

import io
import struct
import zlib
from pathlib import Path

import cv2
import numpy as np
from PIL import Image

SEED = 20261221
FORMATS = {"png": "PNG", "jpg": "JPEG", "bmp": "BMP", "tif": "TIFF", "webp": "WEBP", "ppm": "PPM", "pgm": "PPM"}


def stroke(side_w: int, side_h: int, rng: np.random.Generator, dark: bool = True) -> np.ndarray:
    """A thick line across a (h, w) grey image: ink on paper."""
    img = np.full((side_h, side_w), 255 if dark else 0, np.uint8)
    a = (int(rng.integers(0, side_w // 3 + 1)), int(rng.integers(side_h // 4, 3 * side_h // 4 + 1)))
    b = (int(rng.integers(2 * side_w // 3, side_w)), int(rng.integers(side_h // 4, 3 * side_h // 4 + 1)))
    cv2.line(img, a, b, 0 if dark else 255, max(2, min(side_w, side_h) // 10))
    return img


def encoded(img: Image.Image, fmt: str, **kw) -> bytes:
    buf = io.BytesIO()
    img.save(buf, format=fmt, **kw)
    return buf.getvalue()


def png_chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def png_promising(width: int, height: int, depth: int = 8, colour: int = 0) -> bytes:
    """A PNG whose header promises width x height pixels over a body of a few hundred bytes."""
    ihdr = struct.pack(">IIBBBBB", width, height, depth, colour, 0, 0, 0)
    body = png_chunk(b"IDAT", zlib.compress(b"\0" * 4096))
    return b"\x89PNG\r\n\x1a\n" + png_chunk(b"IHDR", ihdr) + body + png_chunk(b"IEND", b"")


def jpeg_promising(width: int, height: int) -> bytes:
    """A small JPEG whose SOF0 marker is rewritten to promise width x height pixels."""
    data = bytearray(encoded(Image.new("L", (16, 16), 255), "JPEG"))
    at = data.index(b"\xff\xc0")
    data[at + 5 : at + 9] = struct.pack(">HH", height, width)
    return bytes(data)


def bmp_promising(width: int, height: int) -> bytes:
    data = bytearray(encoded(Image.new("L", (4, 4), 255), "BMP"))
    data[18:26] = struct.pack("<ii", width, height)
    return bytes(data)


def tiff_promising(width: int, height: int) -> bytes:
    """An 8x8 TIFF whose width and length tags are rewritten (Pillow writes them as LONG or SHORT)."""
    data = bytearray(encoded(Image.new("L", (8, 8), 255), "TIFF"))
    count = struct.unpack_from("<H", data, 8)[0]
    for i in range(count):
        entry = 10 + 12 * i
        tag, kind = struct.unpack_from("<HH", data, entry)
        if tag in (256, 257):
            value = width if tag == 256 else height
            if kind == 3:
                struct.pack_into("<H", data, entry + 8, min(value, 65535))
            else:
                struct.pack_into("<I", data, entry + 8, value)
    return bytes(data)


def hostile(add) -> None:
    """Headers promising more than their bodies, formats without a size Pillow reads, non-images."""
    for w, h in ((30_000, 30_000), (20_000, 16), (8_000, 7_000), (7_000, 7_000), (2**31 - 1, 2**31 - 1), (0, 10)):
        add(f"promise_png_{w}x{h}.png", png_promising(w, h), "huge header")
        add(f"promise_png16_{w}x{h}.png", png_promising(w, h, 16, 6), "huge header")
    for w, h in ((60_000, 60_000), (65_000, 10), (5_000, 5_000), (1, 1)):
        add(f"promise_jpg_{w}x{h}.jpg", jpeg_promising(w, h), "huge header")
    for w, h in ((30_000, 30_000), (100_000, -100_000), (5_000, 5_000)):
        add(f"promise_bmp_{w}x{h}.bmp", bmp_promising(w, h), "huge header")
    for w, h in ((30_000, 30_000), (4_000_000, 4), (3_000, 3_000)):
        add(f"promise_tif_{w}x{h}.tif", tiff_promising(w, h), "huge header")
    for w, h in ((30_000, 30_000), (3_000, 3_000)):
        add(f"promise_pgm_{w}x{h}.pgm", f"P5\n{w} {h}\n255\n".encode() + b"\xff" * 64, "huge header")
    # Radiance HDR: OpenCV decodes it, Pillow has no reader, so no size before decoding
    add("radiance.png", b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 30000 +X 30000\n" + b"\0" * 64, "no size")
    add("empty.png", b"", "not an image")
    add("text.png", b"hello, this is not an image\n" * 20, "not an image")
    add("html.jpg", b"<html><body>not an image</body></html>", "not an image")
    add("zeros.bmp", b"\0" * 2048, "not an image")
    add("svg.png", b'<svg xmlns="http://www.w3.org/2000/svg"><path d="M0 0L9 9"/></svg>', "not an image")


def odd(add, rng: np.random.Generator) -> None:
    """Sound files of unusual kinds: bit depth, channels, palette, CMYK, degenerate sizes, no stroke."""
    base = stroke(120, 90, rng)
    add("grey16.png", encoded(Image.fromarray(base.astype(np.uint16) * 257), "PNG"), "16-bit")
    ok, png16 = cv2.imencode(".png", cv2.cvtColor(base, cv2.COLOR_GRAY2BGR).astype(np.uint16) * 257)
    add("bgr16.png", png16.tobytes(), "16-bit")
    rgba16 = np.dstack([np.zeros((90, 120, 3), np.uint16), (255 - base).astype(np.uint16) * 257])
    add("rgba16.png", cv2.imencode(".png", rgba16)[1].tobytes(), "16-bit alpha")
    add("grey16.tif", cv2.imencode(".tif", base.astype(np.uint16) * 257)[1].tobytes(), "16-bit")
    add("float.tif", encoded(Image.fromarray(base.astype(np.float32) / 255.0), "TIFF"), "float")
    ink_alpha = Image.fromarray(np.dstack([np.zeros((90, 120, 3), np.uint8), 255 - base]), "RGBA")
    add("alpha_black_bg.png", encoded(ink_alpha, "PNG"), "alpha")
    add("alpha.webp", encoded(ink_alpha, "WEBP", lossless=True), "alpha")
    add("la.png", encoded(Image.fromarray(np.dstack([base, 255 - base]), "LA"), "PNG"), "alpha")
    add("alpha_all_clear.png", encoded(Image.new("RGBA", (64, 64), (0, 0, 0, 0)), "PNG"), "alpha")
    rgb = Image.fromarray(base).convert("RGB")
    add("palette.png", encoded(rgb.convert("P", palette=Image.Palette.ADAPTIVE, colors=4), "PNG"), "palette")
    pal = rgb.convert("P", palette=Image.Palette.ADAPTIVE, colors=4)
    pal.info["transparency"] = 0
    add("palette_transparent.png", encoded(pal, "PNG", transparency=0), "palette")
    add("bilevel.png", encoded(Image.fromarray(base).convert("1"), "PNG"), "1-bit")
    add("bilevel.tif", encoded(Image.fromarray(base).convert("1"), "TIFF"), "1-bit")
    add("cmyk.jpg", encoded(rgb.convert("CMYK"), "JPEG"), "CMYK")
    add("cmyk.tif", encoded(rgb.convert("CMYK"), "TIFF"), "CMYK")
    add("progressive.jpg", encoded(rgb, "JPEG", progressive=True, quality=30), "JPEG")
    for w, h in ((1, 200), (200, 1), (1, 1), (2, 1000), (15, 15), (16, 16), (4000, 3)):
        add(
            f"size_{w}x{h}.png",
            encoded(Image.fromarray(stroke(w, h, rng) if min(w, h) > 3 else np.zeros((h, w), np.uint8)), "PNG"),
            "degenerate size",
        )
    for name, level in (("all_ink", 0), ("all_paper", 255), ("flat_grey", 128)):
        for fmt in ("png", "jpg"):
            add(f"{name}.{fmt}", encoded(Image.new("L", (100, 100), level), FORMATS[fmt]), name.replace("_", " "))
    noise = rng.integers(0, 256, (100, 100), dtype=np.uint8)
    add("noise.png", encoded(Image.fromarray(noise), "PNG"), "noise")
    dust = np.full((400, 400), 255, np.uint8)
    dust[200, 200] = 0
    add("dust.png", encoded(Image.fromarray(dust), "PNG"), "dust")
    add("light_on_dark.png", encoded(Image.fromarray(stroke(150, 150, rng, dark=False)), "PNG"), "inverted")
    exif = Image.Exif()
    exif[0x0112] = 6  # orientation: rotate 90
    add("exif_rotated.jpg", encoded(Image.fromarray(stroke(160, 80, rng)), "JPEG", exif=exif), "EXIF orientation")


def broken(add, rng: np.random.Generator) -> None:
    """Sound strokes cut short, misnamed or with bytes flipped."""
    sound = {
        fmt: encoded(Image.fromarray(stroke(140, 110, rng)), FORMATS[fmt])
        for fmt in ("png", "jpg", "bmp", "tif", "webp")
    }
    for fmt, data in sound.items():
        for frac in (0.02, 0.1, 0.3, 0.5, 0.7, 0.9, 0.99):
            add(f"truncated_{int(frac * 100):02d}.{fmt}", data[: max(1, int(len(data) * frac))], "truncated")
    for fmt, data in sound.items():
        for other in ("png", "jpg", "bmp", "tif"):
            if other != fmt:
                add(f"{fmt}_named.{other}", data, "wrong extension")
    add("png_named.txt", sound["png"], "wrong extension")
    add("png_named.gif", sound["png"], "wrong extension")
    for fmt, data in sound.items():
        for i in range(12):
            flipped = bytearray(data)
            for at in rng.integers(0, len(data), int(rng.integers(1, 9))):
                flipped[at] ^= 1 << int(rng.integers(0, 8))
            add(f"flipped_{i:02d}.{fmt}", bytes(flipped), "bit flips")


def fuzz_images(folder: Path) -> list[tuple[Path, str]]:
    """Every file above written under ``folder``: (path, kind) pairs, the same ones for every call."""
    rng = np.random.default_rng(SEED)
    made: list[tuple[Path, str]] = []

    def add(name: str, data: bytes, kind: str) -> None:
        path = folder / f"{len(made):03d}_{name}"
        path.write_bytes(data)
        made.append((path, kind))

    for fmt, pil in FORMATS.items():  # sound strokes, each format, sizes from a stamp to a scan
        for w, h in ((32, 32), (200, 150), (640, 480), (1200, 90)):
            img = Image.fromarray(stroke(w, h, rng))
            add(f"sound_{w}x{h}.{fmt}", encoded(img, pil), "sound")
    hostile(add)
    odd(add, rng)
    broken(add, rng)
    return made
