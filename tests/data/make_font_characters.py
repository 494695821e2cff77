"""Render the character test sets: 200 characters of the data's test split from fonts the data set does
not come from (the data's glyphs are Arphic's), at 128 px, one PNG per character named by it.

    apt-get install fonts-noto-cjk      # Debian's package: Noto Serif CJK and Noto Sans CJK (SIL OFL 1.1)
    python tests/data/make_font_characters.py

writes tests/data/font_characters/<font>/<character>.png and fonts.json (each font's name, file, face,
version and licence).  The images are what ``python -m calligraphy.eval images`` scores.
"""

import json
import subprocess
from pathlib import Path

import cv2

from calligraphy.eval.characters import split_characters
from calligraphy.writing.font_glyph import GLYPH_SIZE, missing_characters, render_glyph

OUT = Path(__file__).resolve().parent / "font_characters"
N = 200
FONTS = {  # folder: (family, file, face index in the collection, Debian package, licence)
    "noto_serif_sc": (
        "Noto Serif CJK SC",
        "/usr/share/fonts/opentype/noto/NotoSerifCJK-Regular.ttc",
        2,
        "fonts-noto-cjk",
        "SIL Open Font License 1.1",
    ),
    "noto_sans_sc": (
        "Noto Sans CJK SC",
        "/usr/share/fonts/opentype/noto/NotoSansCJK-Regular.ttc",
        2,
        "fonts-noto-cjk",
        "SIL Open Font License 1.1",
    ),
}


def package_version(name: str) -> str:
    return subprocess.run(["dpkg-query", "-W", "-f", "${Version}", name], capture_output=True, text=True).stdout


def main() -> None:
    candidates = split_characters("test", n=None)
    every = [c for c in candidates if all(not missing_characters(c, f, i) for _, f, i, _, _ in FONTS.values())]
    chars = every[:N]
    listing = {}
    for folder, (family, file, index, package, licence) in FONTS.items():
        target = OUT / folder
        target.mkdir(parents=True, exist_ok=True)
        for c in chars:
            cv2.imwrite(str(target / f"{c}.png"), render_glyph(c, file, index, GLYPH_SIZE))
        listing[folder] = {
            "family": family,
            "file": Path(file).name,
            "face": index,
            "package": f"{package} {package_version(package)}",
            "licence": licence,
            "characters": len(chars),
            "size_px": GLYPH_SIZE,
        }
    listing["characters"] = "".join(chars)
    listing["drawn_from"] = (
        "the data's test split (test_fraction 0.2, seed 0), in code-point order, present in every font"
    )
    (OUT / "fonts.json").write_text(json.dumps(listing, indent=1, ensure_ascii=False) + "\n")
    print(f"{len(chars)} characters x {len(FONTS)} fonts -> {OUT}")


if __name__ == "__main__":
    main()
