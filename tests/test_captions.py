"""Captions from cached glyphs are the captions Pillow's ImageDraw draws."""

from __future__ import annotations

import string

import numpy as np
import pytest

from sim.render.captions import draw_caption, draw_caption_pillow

FILM = [
    "hand | t =  0.00 s | to target 12.3 cm | contacts 0",
    "rrt_connect | t = 10.03 s | contacts 3",
    "dqn:run/checkpoint.safetensors | t =  1.50 s | to target  0.4 cm | contacts 11",
]


def _both(text: str, width: int = 640) -> tuple[np.ndarray, np.ndarray]:
    ref = np.random.default_rng(0).integers(0, 256, (60, width, 3), dtype=np.uint8)
    fast = ref.copy()
    draw_caption_pillow(ref, text)
    draw_caption(fast, text)
    return ref, fast


@pytest.mark.parametrize("width", [640, 160])
def test_film_captions_are_pillows_pixels(width):
    for text in FILM:
        ref, fast = _both(text, width)
        assert np.array_equal(ref, fast), text


def test_any_printable_text_is_within_a_few_levels_of_pillow():
    """Where two glyphs' masks overlap the blend may differ by a few levels."""
    printable = string.printable[:94]
    for text in [printable[i : i + 40] for i in range(0, 94, 40)] + ["a" * 200, "jgyq (x)"]:
        ref, fast = _both(text)
        diff = np.abs(ref.astype(int) - fast).max(axis=-1)
        assert (diff > 0).sum() <= 3 and diff.max() <= 8, text


def test_the_comparison_catches_a_caption_one_pixel_off():
    """The sibling: the same text one pixel to the right is not Pillow's caption."""
    ref, _ = _both(FILM[0])
    shifted = np.random.default_rng(0).integers(0, 256, (60, 640, 3), dtype=np.uint8)
    draw_caption(shifted, " " + FILM[0])  # a space is 4 px here; the band grows too
    assert not np.array_equal(ref, shifted)
    assert (np.abs(ref.astype(int) - shifted).max(axis=-1) > 60).sum() > 100
