"""A whole character's image cut into the data's strokes (calligraphy/writing/character_image.py)."""

import cv2
import numpy as np
import pytest

from calligraphy.eval.characters import split_characters
from calligraphy.writing.character import CharacterError, character_strokes
from calligraphy.writing.character_image import WORK, character_box, image_strokes, iou

# a similarity of a data glyph into a photo-sized frame: 4 degrees, 1.1 x, shifted
ANGLE, SCALE, SHIFT, FRAME = np.deg2rad(4.0), 1.1, (40.0, 70.0), (400, 400)
SIMILARITY = np.array(
    [
        [SCALE * np.cos(ANGLE), -SCALE * np.sin(ANGLE), SHIFT[0]],
        [SCALE * np.sin(ANGLE), SCALE * np.cos(ANGLE), SHIFT[1]],
    ]
)


def photographed(char: str, a: np.ndarray = SIMILARITY):
    """The data's glyph of ``char`` (at WORK px) drawn through ``a`` into a grey photo-sized frame,
    dark ink on light paper; and each stroke's outline drawn the same way."""
    masks = character_strokes(char).reference(WORK).numpy()
    strokes = np.stack([cv2.warpAffine(m.astype(np.float32), a, FRAME, flags=cv2.INTER_LINEAR) for m in masks])
    gray = np.where(strokes.max(0) > 0.5, 30, 225).astype(np.uint8)
    return gray, strokes


def in_box(image_px: np.ndarray, box) -> np.ndarray:
    """An image-frame mask resampled into the registration's character box."""
    x0, y0, side = box
    s = WORK / side
    return cv2.warpAffine(image_px, np.array([[s, 0, -x0 * s], [0, s, -y0 * s]]), (WORK, WORK)) > 0.5


def test_registration_recovers_a_known_similarity_to_within_a_pixel():
    gray, _ = photographed("永")
    reg = image_strokes(gray, "永", ink_is_dark=True).registration
    x0, y0, side = reg.box
    for median, own in zip(character_strokes("永").medians(), reg.strokes):
        px = median * WORK
        truth = px @ SIMILARITY[:, :2].T + SIMILARITY[:, 2]
        for a in (reg.glyph_to_box, own):  # the global affine, and each stroke's own
            ours = (px @ a[:, :2].T + a[:, 2]) / WORK * side + (x0, y0)
            assert np.abs(ours - truth).max() < 1.0


def test_segmentation_gives_back_the_data_strokes():
    """20 characters of the test split, each photographed through the similarity: every stroke cut from
    the image overlaps the true stroke at IoU >= 0.8, and 0.95 on average."""
    ious = []
    for char in split_characters("test", n=20):
        gray, truth = photographed(char)
        cut = image_strokes(gray, char, ink_is_dark=True)
        ious += [iou(ours, in_box(t, cut.registration.box)) for ours, t in zip(cut.ink, truth)]
    assert min(ious) >= 0.8 and np.mean(ious) >= 0.95, (min(ious), np.mean(ious))


def test_light_ink_on_dark_paper_and_the_box_follow_the_ink():
    gray, _ = photographed("八")
    dark = image_strokes(gray, "八", ink_is_dark=True)
    light = image_strokes(255 - gray, "八", ink_is_dark=False)
    assert all(iou(a, b) > 0.99 for a, b in zip(dark.ink, light.ink))
    glyph = character_strokes("八").reference(WORK).numpy().max(0)
    ink = (gray < 128).astype(np.uint8)
    x0, y0, side = character_box(ink, glyph)
    assert x0 < np.nonzero(ink)[1].min() and x0 + side > np.nonzero(ink)[1].max()


def test_registered_medians_write_the_oracle_in_the_image_box():
    gray, _ = photographed("永")
    cut = image_strokes(gray, "永", ink_is_dark=True)
    wps = cut.oracle(6, 0.01, 0.2)
    assert wps.shape == (5, 6, 3) and bool(((wps >= 0) & (wps <= 1)).all())
    # each stroke's first waypoint lies on its own cut ink
    for stroke, ink in zip(wps.numpy(), cut.ink):
        u, v = (stroke[0, :2] * WORK).astype(int)
        near = ink[max(v - 4, 0) : v + 5, max(u - 4, 0) : u + 5]
        assert near.any()


@pytest.mark.parametrize(
    "gray, message",
    [
        (np.full((200, 200), 240, np.uint8), "no ink"),
        (np.where(np.arange(200)[None, :] < 180, 20, 240).repeat(200, 0).astype(np.uint8), "mostly ink"),
    ],
)
def test_an_image_without_a_character_is_refused(gray, message):
    with pytest.raises(CharacterError, match=message):
        image_strokes(gray, "永", ink_is_dark=True)
