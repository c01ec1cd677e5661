"""Text captions and the need-forecast panel on video frames (true tuple, predictions, robot status)."""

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


def forecast_bars(
    frame: np.ndarray, values: dict[str, float], threshold: float, title: str = "needed within 30 s"
) -> np.ndarray:
    """``frame`` (H, W, 3) uint8 with a panel of horizontal bars at its bottom right, one per entry
    of ``values`` (object -> probability in [0, 1]), and the commit ``threshold`` as a tick."""
    bad = {k: v for k, v in values.items() if not (np.isfinite(v) and 0.0 <= v <= 1.0)}
    if bad or not 0.0 <= threshold <= 1.0:
        raise ValueError(f"forecast bars need probabilities in [0, 1]; got {bad or threshold}")
    image = Image.fromarray(frame)
    draw = ImageDraw.Draw(image)
    row, label_w, bar_w = 14, 78, 100
    width, height = label_w + bar_w + 12, row * (len(values) + 1) + 6
    left, top = image.width - width, image.height - height
    draw.rectangle([left, top, image.width, image.height], fill=(0, 0, 0))
    draw.text((left + 6, top + 3), title, fill=(255, 255, 255), font=_FONT)
    for i, (name, value) in enumerate(values.items()):
        y = top + 3 + row * (i + 1)
        draw.text((left + 6, y), name, fill=(255, 255, 255), font=_FONT)
        x0 = left + label_w
        draw.rectangle([x0, y + 2, x0 + bar_w, y + row - 3], outline=(90, 90, 90))
        colour = (80, 200, 120) if value >= threshold else (200, 170, 60)
        if value > 0:
            draw.rectangle([x0, y + 2, x0 + round(bar_w * value), y + row - 3], fill=colour)
        tick = x0 + round(bar_w * threshold)
        draw.line([tick, y, tick, y + row - 1], fill=(255, 80, 80))
    return np.asarray(image)
