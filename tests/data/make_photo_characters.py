"""Render the photo-like character fixtures: a font's glyph put on paper and taken as a scanner or a phone
would take it (a grey paper, a tilt, uneven light and a shadow, defocus, sensor noise, JPEG), with the
glyph's true ink in the same frame beside each.

    apt-get install fonts-noto-cjk      # Debian's package: Noto Serif CJK and Noto Sans CJK (SIL OFL 1.1)
    python tests/data/make_photo_characters.py

writes tests/data/photo_characters/<character>.jpg, its truth/<character>.png (the glyph's ink through the
same geometry, before any light or noise: what a written character is scored against) and conditions.json
(each character's font and condition, each condition's settings, the seed).  These are synthetic: no photograph
whose licence allows committing it was at hand, so the conditions a photograph brings are made here, each
a number in CONDITIONS, and a real photograph is one ``python write.py image=... character=...`` away.
"""

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np

from calligraphy.writing.font_glyph import render_glyph

OUT = Path(__file__).resolve().parent / "photo_characters"
SEED = 0
GLYPH_PX = 300  # the character box's side on the page, px: a phone photo of one character on an A5 sheet
FRAME = (640, 480)  # (width, height) of each picture, px
SERIF = ("/usr/share/fonts/opentype/noto/NotoSerifCJK-Regular.ttc", 2, "Noto Serif CJK SC")
SANS = ("/usr/share/fonts/opentype/noto/NotoSansCJK-Regular.ttc", 2, "Noto Sans CJK SC")
FIXTURES = {  # character: (its font, how it is taken): each condition once in each font
    "永": (SERIF, "scan"),
    "保": (SANS, "scan"),
    "水": (SERIF, "grey_paper"),
    "家": (SANS, "grey_paper"),
    "国": (SERIF, "photo_uneven_light"),
    "明": (SANS, "photo_uneven_light"),
}


@dataclass
class Condition:
    """How one picture is taken: the paper and ink levels (0 black, 1 white), the geometry, the light, the camera."""

    paper: float  # the paper's level under full light
    ink: float
    rotation_deg: float
    tilt: float  # perspective: each corner of the page moved by up to this share of the frame (0: a flat scan)
    texture: float  # the paper's fibres and grain: amplitude of low-frequency noise (share of the level)
    light_gradient: float  # the light falls by this share from one corner of the frame to the other
    vignette: float  # and by this share from the centre to the corners
    shadow: float  # a soft band (a hand's or a phone's shadow) darker by this share; 0: none
    blur_px: float  # defocus, the Gaussian sigma
    noise: float  # sensor noise, std (share of the level)
    jpeg_quality: int


CONDITIONS = {
    "scan": Condition(0.93, 0.12, 2.5, 0.0, 0.03, 0.08, 0.0, 0.0, 0.6, 0.01, 85),
    "grey_paper": Condition(0.62, 0.18, -1.5, 0.0, 0.05, 0.12, 0.05, 0.0, 0.8, 0.02, 80),
    "photo_uneven_light": Condition(0.90, 0.10, 4.0, 0.06, 0.03, 0.45, 0.25, 0.30, 1.2, 0.025, 75),
}


def geometry(cond: Condition, rng: np.random.Generator) -> np.ndarray:
    """The 3x3 map of the glyph's square (GLYPH_PX) into the frame: rotated about its centre, placed off
    the centre, and through a perspective whose corners move by up to ``tilt`` of the frame."""
    w, h = FRAME
    centre = np.array([w / 2 + rng.uniform(-40, 40), h / 2 + rng.uniform(-20, 20)])
    t = np.deg2rad(cond.rotation_deg)
    rot = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
    square = np.array([[0, 0], [GLYPH_PX, 0], [GLYPH_PX, GLYPH_PX], [0, GLYPH_PX]], np.float64)
    placed = (square - GLYPH_PX / 2) @ rot.T + centre
    moved = placed + rng.uniform(-1, 1, (4, 2)) * cond.tilt * np.array([w, h])
    return cv2.getPerspectiveTransform(square.astype(np.float32), moved.astype(np.float32))


def light_field(cond: Condition, rng: np.random.Generator) -> np.ndarray:
    """(H, W) multiplier of the paper's level: a gradient, a vignette, a soft shadow band."""
    w, h = FRAME
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    u, v = x / w, y / h
    angle = rng.uniform(0, 2 * np.pi)
    along = (np.cos(angle) * (u - 0.5) + np.sin(angle) * (v - 0.5)) / np.sqrt(0.5) + 0.5  # 0..1 across the frame
    light = 1.0 - cond.light_gradient * np.clip(along, 0, 1)
    light *= 1.0 - cond.vignette * ((u - 0.5) ** 2 + (v - 0.5) ** 2) / 0.5
    if cond.shadow > 0:
        edge = rng.uniform(0.55, 0.75)  # the shadow's edge crosses the frame, soft over a tenth of it
        light *= 1.0 - cond.shadow / (1.0 + np.exp(-(u + 0.4 * v - edge) / 0.05))
    return light


def paper_texture(cond: Condition, rng: np.random.Generator) -> np.ndarray:
    w, h = FRAME
    grain = cv2.GaussianBlur(rng.normal(0, 1, (h, w)).astype(np.float32), (0, 0), 6.0)
    return 1.0 + cond.texture * grain / max(float(grain.std()), 1e-6)


def picture(glyph: np.ndarray, cond: Condition, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(the picture as JPEG bytes' decoded uint8, the true ink {0, 255}) of a glyph (uint8, dark on white)."""
    w, h = FRAME
    homography = geometry(cond, rng)
    ink = cv2.warpPerspective(1.0 - glyph.astype(np.float32) / 255.0, homography, (w, h), flags=cv2.INTER_LINEAR)
    truth = np.where(ink >= 0.5, 255, 0).astype(np.uint8)
    level = (cond.paper - (cond.paper - cond.ink) * ink) * paper_texture(cond, rng) * light_field(cond, rng)
    level = cv2.GaussianBlur(level.astype(np.float32), (0, 0), cond.blur_px)
    level += rng.normal(0, cond.noise, level.shape).astype(np.float32)
    gray = np.clip(level * 255 + 0.5, 0, 255).astype(np.uint8)
    ok, jpeg = cv2.imencode(".jpg", gray, [cv2.IMWRITE_JPEG_QUALITY, cond.jpeg_quality])
    assert ok
    return jpeg, truth


def main() -> None:
    rng = np.random.default_rng(SEED)
    (OUT / "truth").mkdir(parents=True, exist_ok=True)
    for char, ((font, face, _), condition) in FIXTURES.items():
        jpeg, truth = picture(render_glyph(char, font, face, GLYPH_PX), CONDITIONS[condition], rng)
        (OUT / f"{char}.jpg").write_bytes(jpeg.tobytes())
        cv2.imwrite(str(OUT / "truth" / f"{char}.png"), truth)
    listing = {
        "fixtures": {
            c: {"family": family, "file": Path(f).name, "face": i, "condition": cond}
            for c, ((f, i, family), cond) in FIXTURES.items()
        },
        "conditions": {k: asdict(v) for k, v in CONDITIONS.items()},
        "glyph_px": GLYPH_PX,
        "frame": FRAME,
        "seed": SEED,
        "made_by": "tests/data/make_photo_characters.py (synthetic: a font's glyph taken through these conditions)",
    }
    (OUT / "conditions.json").write_text(json.dumps(listing, indent=1, ensure_ascii=False) + "\n")
    print(f"{len(FIXTURES)} characters in {len(CONDITIONS)} conditions -> {OUT}")


if __name__ == "__main__":
    main()
