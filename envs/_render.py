"""A tiny numpy rasteriser for ``render_mode="rgb_array"`` (no pygame needed).

Shapes are drawn by evaluating their signed distance over the whole pixel grid at once.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Color = tuple[int, int, int]


class Canvas:
    """An RGB image of ``height`` × ``width`` pixels, origin top-left, y pointing down."""

    def __init__(self, width: int, height: int, background: Color = (255, 255, 255)) -> None:
        self.image = np.empty((height, width, 3), dtype=np.uint8)
        self.image[...] = background
        self._y, self._x = np.mgrid[0:height, 0:width].astype(np.float32) + 0.5

    def _paint(self, mask: NDArray[np.bool_], color: Color) -> None:
        self.image[mask] = color

    def rect(self, x0: float, y0: float, x1: float, y1: float, color: Color) -> None:
        """Axis-aligned filled rectangle between corners (x0, y0) and (x1, y1)."""
        xa, xb = sorted((x0, x1))
        ya, yb = sorted((y0, y1))
        self._paint((self._x >= xa) & (self._x <= xb) & (self._y >= ya) & (self._y <= yb), color)

    def line(self, p0: tuple[float, float], p1: tuple[float, float], width: float, color: Color) -> None:
        """Segment from p0 to p1 with round caps, ``width`` pixels thick."""
        (x0, y0), (x1, y1) = p0, p1
        dx, dy = x1 - x0, y1 - y0
        length2 = dx * dx + dy * dy
        t = 0.0 if length2 == 0 else np.clip(((self._x - x0) * dx + (self._y - y0) * dy) / length2, 0.0, 1.0)
        dist2 = (self._x - (x0 + t * dx)) ** 2 + (self._y - (y0 + t * dy)) ** 2
        self._paint(dist2 <= (width / 2) ** 2, color)

    def circle(self, center: tuple[float, float], radius: float, color: Color) -> None:
        """Filled disc."""
        cx, cy = center
        self._paint((self._x - cx) ** 2 + (self._y - cy) ** 2 <= radius**2, color)
