"""Text captions on video frames (true tuple, predictions, robot status)."""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw, ImageFont

_FONT = ImageFont.load_default()


def caption(
    frame: np.ndarray, lines: list[str], colour: tuple[int, int, int] = (255, 255, 255)
) -> np.ndarray:
    """``frame`` (H, W, 3) uint8 with ``lines`` written top-left on a dark band."""
    image = Image.fromarray(frame)
    draw = ImageDraw.Draw(image)
    height = 14 * len(lines) + 6
    draw.rectangle([0, 0, image.width, height], fill=(0, 0, 0))
    for i, text in enumerate(lines):
        draw.text((6, 3 + 14 * i), text, fill=colour, font=_FONT)
    return np.asarray(image)
