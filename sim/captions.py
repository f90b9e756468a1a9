"""Captions of off-screen frames: a line of text on a dark band, drawn with Pillow.

Drawn into the RGB pixels after the GL frame is read back, so it costs no GL
time and looks the same on every backend.
"""

from __future__ import annotations

import numpy as np

_FONTS: dict[int, object] = {}


def draw_caption(frame: np.ndarray, text: str, size: int = 16) -> None:
    """Write ``text`` on a dark band at the top-left of ``frame`` (in place)."""
    from PIL import Image, ImageDraw, ImageFont

    font = _FONTS.get(size)
    if font is None:
        try:
            font = ImageFont.load_default(size=size)
        except TypeError:  # Pillow < 10.1: fixed bitmap font
            font = ImageFont.load_default()
        _FONTS[size] = font
    band_h = min(frame.shape[0], size + 10)
    band = Image.fromarray(frame[:band_h])
    draw = ImageDraw.Draw(band)
    width = min(frame.shape[1], int(draw.textlength(text, font=font)) + 14)
    draw.rectangle((0, 0, width, band_h), fill=(20, 20, 24))
    draw.text((7, 4), text, fill=(245, 245, 245), font=font)
    frame[:band_h] = np.asarray(band)
