"""Captions of off-screen frames: a line of text on a dark band, drawn with Pillow.

Drawn into the RGB pixels after the GL frame is read back, so it costs no GL
time and looks the same on every backend. Each character (and each word) is
rendered by Pillow once and kept (:func:`_glyph`, :func:`_word`); a caption is
then those masks placed at Pillow's own advances and blended as Pillow blends
text, through a lookup table -- the same pixels as ``ImageDraw.text``
(``tests/test_captions.py``) in ~0.2 ms instead of ~0.5 ms, which every film
frame pays (its caption changes with the clock).
"""

from __future__ import annotations

import numpy as np

_FONTS: dict[int, object] = {}
_GLYPHS: dict[tuple[int, str], tuple[np.ndarray, int, int, float]] = {}
_WORDS: dict[tuple[int, str], tuple[np.ndarray, int, int, float]] = {}
_BAND = (20, 20, 24)
_INK = np.array([245, 245, 245])


def _ink_over_band() -> np.ndarray:
    """``(256, 3)`` uint8: the ink blended over the band through each mask value, with
    Pillow's integer rounding (``BLEND`` in its ``Draw.c``)."""
    a = np.arange(256)[:, None]
    tmp = (_INK - np.array(_BAND)) * a + 128
    return (np.array(_BAND) + ((tmp + (tmp >> 8)) >> 8)).astype(np.uint8)


_INK_OVER_BAND = _ink_over_band()


def _font(size: int):
    from PIL import ImageFont

    font = _FONTS.get(size)
    if font is None:
        try:
            font = ImageFont.load_default(size=size)
        except TypeError:  # Pillow < 10.1: fixed bitmap font
            font = ImageFont.load_default()
        _FONTS[size] = font
    return font


def _glyph(size: int, ch: str) -> tuple[np.ndarray, int, int, float]:
    """``(mask (h, w) uint8, left, top, advance)`` of one character, rendered once."""
    glyph = _GLYPHS.get((size, ch))
    if glyph is None:
        from PIL import Image, ImageDraw

        font = _font(size)
        left, top, right, bottom = font.getbbox(ch)
        image = Image.new("L", (max(right - left, 1), max(bottom - top, 1)))
        ImageDraw.Draw(image).text((-left, -top), ch, fill=255, font=font)
        glyph = _GLYPHS[(size, ch)] = (np.asarray(image), left, top, float(font.getlength(ch)))
    return glyph


def _word(size: int, word: str) -> tuple[np.ndarray, int, int, float]:
    """:func:`_glyph` for a run of characters: their glyphs merged as :func:`draw_caption`
    merges them (the maximum of the masks), so a caption's words that repeat from
    frame to frame ("contacts", "|") are placed once each, not glyph by glyph.
    Exact only where the advances are whole pixels (:func:`draw_caption` checks)."""
    run = _WORDS.get((size, word))
    if run is None:
        parts, pen = [], 0.0
        for ch in word:
            mask, left, top, advance = _glyph(size, ch)
            parts.append((mask, int(pen) + left, top))
            pen += advance
        x0, y0 = min(x for _, x, _ in parts), min(y for _, _, y in parts)
        w = max(x + m.shape[1] for m, x, _ in parts) - x0
        h = max(y + m.shape[0] for m, _, y in parts) - y0
        merged = np.zeros((h, w), dtype=np.uint8)
        for mask, x, y in parts:
            sub = merged[y - y0 : y - y0 + mask.shape[0], x - x0 : x - x0 + mask.shape[1]]
            np.maximum(sub, mask, out=sub)
        if len(_WORDS) > 4096:  # numbers change every frame: keep the cache bounded
            _WORDS.clear()
        run = _WORDS[(size, word)] = (merged, x0, y0, pen)
    return run


def draw_caption_pillow(frame: np.ndarray, text: str, size: int = 16) -> None:
    """:func:`draw_caption` through ``ImageDraw`` (the reference, and for odd text)."""
    from PIL import Image, ImageDraw

    font = _font(size)
    band_h = min(frame.shape[0], size + 10)
    band = Image.fromarray(frame[:band_h])
    draw = ImageDraw.Draw(band)
    width = min(frame.shape[1], int(draw.textlength(text, font=font)) + 14)
    draw.rectangle((0, 0, width, band_h), fill=_BAND)
    draw.text((7, 4), text, fill=tuple(int(v) for v in _INK), font=font)
    frame[:band_h] = np.asarray(band)


def draw_caption(frame: np.ndarray, text: str, size: int = 16) -> None:
    """Write ``text`` on a dark band at the top-left of ``frame`` (in place)."""
    from PIL import ImageFont

    font = _font(size)
    # per-glyph placement is Pillow's basic layout without kerning (this font has none)
    basic = getattr(font, "layout_engine", None) == ImageFont.Layout.BASIC
    if not basic or not text.isprintable() or frame.shape[1] < 2:
        draw_caption_pillow(frame, text, size)
        return
    band_h = min(frame.shape[0], size + 10)
    pen, placed = 0.0, []
    for k, word in enumerate(text.split(" ")):
        if k:
            pen += _glyph(size, " ")[3]
        if not word:
            continue
        mask, left, top, advance = _word(size, word)
        if pen.is_integer() and advance.is_integer():  # glyph offsets add up exactly
            placed.append((mask, 7 + int(pen) + left, 4 + top))
            pen += advance
            continue
        for ch in word:  # fractional advances: place each glyph where Pillow does
            mask, left, top, advance = _glyph(size, ch)
            placed.append((mask, 7 + int(pen) + left, 4 + top))
            pen += advance
    width = min(frame.shape[1], int(pen) + 14)
    band = frame[:band_h, : width + 1]  # Pillow's rectangle includes its right edge
    alpha = np.zeros(band.shape[:2], dtype=np.uint8)
    for mask, x, y in placed:
        x0, y0 = max(x, 0), max(y, 0)
        sub = alpha[y0 : y + mask.shape[0], x0 : x + mask.shape[1]]
        np.maximum(
            sub, mask[y0 - y : y0 - y + sub.shape[0], x0 - x : x0 - x + sub.shape[1]], out=sub
        )
    # every glyph lies on the band, so the blend is of the ink over the band colour
    band[:] = _INK_OVER_BAND[alpha]
