"""A top-down picture of a SUMO network without sumo-gui: roads, vehicles coloured by speed, lights.

:func:`draw` turns lane shapes (from the built ``.net.xml``) and the positions and speeds of
the vehicles into an RGB array with Pillow (a dependency of matplotlib). Vehicles go from red
(standing) through yellow to green (at ``max_speed``); autonomous vehicles get a blue ring;
each lane controlled by a light ends in a bar of its signal's colour. A long, flat network
(the bottleneck) is stretched vertically so that its lanes stay visible.
"""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw

BACKGROUND = (236, 236, 230)
ROAD = (120, 120, 120)
JUNCTION = (150, 150, 150)
SIGNAL = {"G": (0, 170, 0), "g": (0, 170, 0), "y": (235, 190, 0), "Y": (235, 190, 0), "r": (210, 0, 0),
          "R": (210, 0, 0), "u": (235, 120, 0), "o": (90, 90, 90), "O": (90, 90, 90), "s": (120, 0, 120)}
LANE_WIDTH = 3.2


def speed_colour(speed: float, max_speed: float) -> tuple[int, int, int]:
    """Red at 0, yellow at half of ``max_speed``, green at ``max_speed``."""
    f = float(np.clip(speed / max_speed, 0.0, 1.0)) if max_speed > 0 else 0.0
    if f < 0.5:
        return 220, int(40 + 360 * f), 30
    return int(220 - 400 * (f - 0.5)), 200, 30


class Canvas:
    """The static part of a picture (roads, the world-to-pixel map), drawn once per network."""

    def __init__(self, lane_shapes: dict[str, np.ndarray], width: int = 720, min_aspect: float = 1 / 5):
        self.lane_shapes = lane_shapes
        pts = np.concatenate(list(lane_shapes.values())) if lane_shapes else np.zeros((1, 2))
        self.lo = pts.min(0) - 10.0
        span = np.maximum(pts.max(0) + 10.0 - self.lo, 1.0)
        self.sx = self.sy = (width - 20) / span[0]
        if span[1] * self.sy < min_aspect * width:
            self.sy = min_aspect * width / span[1]  # a long, flat network: stretch it vertically
        self.width, self.height = width, int(span[1] * self.sy) + 40
        self.background = Image.new("RGB", (self.width, self.height), BACKGROUND)
        d = ImageDraw.Draw(self.background)
        for lane, shape in lane_shapes.items():
            extent = np.abs(shape[-1] - shape[0])
            scale = self.sy if extent[0] >= extent[1] else self.sx
            w = max(2, int(round(LANE_WIDTH * scale * 0.9)))
            d.line([tuple(q) for q in self.px(shape)], fill=JUNCTION if lane.startswith(":") else ROAD, width=w)

    def px(self, p: np.ndarray) -> np.ndarray:
        p = np.atleast_2d(p)
        return np.column_stack([10 + (p[:, 0] - self.lo[0]) * self.sx, self.height - 10 - (p[:, 1] - self.lo[1]) * self.sy])

    def draw(self, xy: np.ndarray, speeds: np.ndarray, max_speed: float, lights: dict[str, str] | None = None,
             autonomous: np.ndarray | None = None, caption: str = "") -> np.ndarray:
        img = self.background.copy()
        d = ImageDraw.Draw(img)
        for lane, ch in (lights or {}).items():
            shape = self.lane_shapes.get(lane)
            if shape is None or len(shape) < 2:
                continue
            end, before = shape[-1], shape[-2]
            direction = (end - before) / max(np.linalg.norm(end - before), 1e-9)
            a, b = self.px(end - 8.0 * direction)[0], self.px(end)[0]
            d.line([tuple(a), tuple(b)], fill=SIGNAL.get(ch, (0, 0, 0)), width=max(4, int(2 * LANE_WIDTH * self.sx)))
        r = max(2.0, 2.4 * min(self.sx, self.sy))
        auto = np.zeros(len(xy), bool) if autonomous is None else autonomous
        for (x, y), v, av in zip(self.px(xy) if len(xy) else [], speeds, auto):
            d.ellipse([x - r, y - r, x + r, y + r], fill=speed_colour(v, max_speed),
                      outline=(30, 60, 230) if av else None, width=2 if av else 0)
        if caption:
            d.text((6, 4), caption, fill=(20, 20, 20))
        return np.asarray(img, dtype=np.uint8)


def draw(lane_shapes: dict[str, np.ndarray], xy: np.ndarray, speeds: np.ndarray, max_speed: float,
         lights: dict[str, str] | None = None, autonomous: np.ndarray | None = None, caption: str = "",
         width: int = 720, min_aspect: float = 1 / 5) -> np.ndarray:
    """The picture as a ``height × width × 3`` uint8 array (see the module docstring).

    ``lights`` maps a lane id to the signal character (``G``, ``y``, ``r``) of the link it feeds.
    """
    return Canvas(lane_shapes, width, min_aspect).draw(xy, speeds, max_speed, lights, autonomous, caption)
