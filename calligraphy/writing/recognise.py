"""Which of the data's characters a character image shows: a shortlist by descriptor, verified by registration.

1. **Shortlist.** The image's ink is compared with every data character's descriptor
   (``calligraphy.writing.glyph_gallery``: moment and pseudo-2D line-density normalised 8-direction
   gradient features, cached); the ``shortlist`` nearest by cosine are the candidates.
2. **Verification.** Each candidate's glyph is registered to the image by the global affine of a named
   character's path (``calligraphy.writing.character_image``: the bounding boxes, then ECC coarse to
   fine; about 0.05 s a candidate, where the strokes' own affines would take 2 s more).  A candidate's
   score is its descriptor similarity plus ``registration_weight`` times the IoU of its registered glyph
   with the ink: an affine cannot move one part of a glyph against another, so a font that places a
   radical elsewhere than the data's Kai hand lowers the true character's IoU as much as a wrong
   character's, and the IoU alone chose worse than the descriptor alone; added to it, it settles the
   near ties (on the tuning font, WenQuanYi Zen Hei: the descriptor's first 82%, the IoU's first 76%, the
   score's 84%).  The best-scored candidate is read, and only its strokes are registered one by one and
   cut (``image_strokes``).
3. **Confidence** is the margin of that score over the runner-up's, as a share of ``full_margin`` (1 at
   or above it), and 0 where the best registration explains less than ``min_registration_iou`` of the
   ink (no candidate is the character).  A reading below ``min_confidence`` is unsure: the caller
   takes the skeleton path (``calligraphy.writing.skeleton_strokes``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from calligraphy.writing import character_image as ci
from calligraphy.writing.character_image import ImageStrokes, character_ink, image_strokes
from calligraphy.writing.glyph_gallery import gallery, glyph


@dataclass(frozen=True)
class RecognitionConfig:
    # candidates the descriptor's shortlist hands to registration (about 0.05 s each on the 2-core CPU);
    # on the tuning font the true character is among the first 10 for 94%, the first 20 for 97%
    shortlist: int = 10
    # a choice: a reading less sure than this takes the skeleton path instead (a margin of 0.006 in the
    # score); tuned on the tuning font, the share read right or counted within one is flat from 0.2 to 0.4
    min_confidence: float = 0.3
    full_margin: float = 0.02  # a score margin over the runner-up of this much is full confidence
    registration_weight: float = 0.15  # the registration IoU's weight in a candidate's score (0.1-0.3 alike)
    # below: no candidate explains the ink (confidence 0); a font's true character registers at 0.4-0.6
    min_registration_iou: float = 0.35


@dataclass
class Reading:
    character: str  # the candidate read (the best registered), even where unsure
    confidence: float  # in [0, 1]
    # per candidate, best score first: character, similarity, registration_iou, score
    candidates: list[dict] = field(default_factory=list)
    strokes: ImageStrokes | None = None  # the image cut into the read character's strokes

    def sure(self, config: RecognitionConfig) -> bool:
        return self.confidence >= config.min_confidence

    def record(self) -> dict:
        return {
            "character": self.character,
            "confidence": round(self.confidence, 3),
            "candidates": self.candidates,
        }


def confidence(scores: list[float], ious: list[float], config: RecognitionConfig) -> float:
    """The best score's margin over the runner-up's, as a share of ``full_margin``; 0 where no candidate's
    registration explains ``min_registration_iou`` of the ink."""
    if max(ious) < config.min_registration_iou:
        return 0.0
    ranked = sorted(scores, reverse=True)
    margin = ranked[0] - (ranked[1] if len(ranked) > 1 else 0.0)
    return float(np.clip(margin / config.full_margin, 0.0, 1.0))


def global_fit(ink: np.ndarray, char: str) -> float:
    """How much of the ink the data's glyph of ``char`` explains under its global affine (IoU)."""
    shape = glyph(char, ci.WORK)
    fixed = (ci.resample_box(ink, ci.character_box(ink, shape)) >= 0.5).astype(np.float32)
    if not fixed.any():
        return 0.0
    a = ci.ecc(fixed, shape, ci.bbox_affine(shape, fixed), ci.BLURS[:2], f=0.25)
    a = ci.ecc(fixed, shape, a, ci.BLURS[2:], f=0.5)
    return ci.iou(ci.warp(shape, a), fixed)


def recognise(gray: np.ndarray, ink_is_dark: bool, config: RecognitionConfig | None = None) -> Reading:
    """Read the character of a character image (uint8 gray) among the data's; the caller has checked its ink."""
    config = config or RecognitionConfig()
    ink = character_ink(gray, ink_is_dark)
    shortlist = gallery().nearest(ink, config.shortlist)
    ious = [global_fit(ink, char) for char, _ in shortlist]
    scores = [sim + config.registration_weight * r for (_, sim), r in zip(shortlist, ious)]
    candidates = [
        {"character": char, "similarity": round(sim, 4), "registration_iou": round(r, 4), "score": round(x, 4)}
        for (char, sim), r, x in zip(shortlist, ious, scores)
    ]
    candidates.sort(key=lambda c: -c["score"])
    read, sure = shortlist[int(np.argmax(scores))][0], confidence(scores, ious, config)
    cut = image_strokes(gray, read, ink_is_dark) if sure >= config.min_confidence else None
    return Reading(read, sure, candidates, cut)
