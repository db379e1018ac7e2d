"""A fast drawing of Gymnasium CarRacing's ``state_pixels`` picture (96×96×3 uint8), in numba.

Gymnasium draws each observation on a 1000×800 pygame surface and shrinks it with
``smoothscale`` to 96×96 (x × 0.096, y × 0.12: the picture is squashed). This module draws the
same picture directly at 96×96:

* **Scene (rows 0–83)**: the same polygons in the same order (background field, the 400 grass
  squares, the road tiles and red/white kerbs, then the car: each wheel, its grey stripe, the
  four hull parts), the same camera (zoom-in of the first second, the view turned with the car,
  the car at (500, 200) of the unflipped surface), transformed with Gymnasium's arithmetic and
  truncated to whole source pixels as pygame does. Each polygon is filled, in painter's order,
  on a palette canvas of 4 × 3 samples per output pixel (8 × 6 for the first 10 frames of the
  zoom-in, whose polygons are tiny) placed at the source positions they stand for; pygame's inclusive pixel spans (and, for the
  anti-aliased gfxdraw polygons, their outline) are modelled by widening each polygon's span by
  a fixed part of a source pixel (:data:`GROW_AA`, :data:`GROW_PLAIN`, measured against pygame).
  Each output pixel is the mean of its samples: the box average that ``smoothscale`` computes
  over the ≈ 10.4 × 8.3 source pixels it covers.
* **Indicator bar (rows 84–95)**: exact. The bar's rectangles (speed, the four ABS sensors,
  steering, gyroscope) are pygame's integer pixel rectangles, drawn in order, then the score
  text (rendered once per string with pygame's own font and cached); the box average of each
  piece is computed in closed form.

:class:`Renderer` draws one environment's frame: it reads the car's Box2D state, the bar's
values and the score, and calls the compiled :func:`_render_one`, which takes only arrays (the
track's polygons from :class:`TrackPicture`, whose tile colours the environment shares).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

SRC_W, SRC_H = 1000, 800  # Gymnasium's WINDOW_W, WINDOW_H
OUT = 96  # STATE_W == STATE_H
SCENE_ROWS = 84  # output rows above the indicator bar (source rows 0..699 after the flip)
BAR_TOP = 700  # first source row of the bar (H - 5h)
SX = OUT / SRC_W  # 0.096
SY = OUT / SRC_H  # 0.12

#: span widening, in source pixels, of gfxdraw's aapolygon + filled_polygon (road, grass, field)
GROW_AA = 0.75
#: span widening of pygame.draw.polygon (the car): its inclusive integer spans
GROW_PLAIN = 0.25

# the car's shapes, as in Gymnasium's car_dynamics (SIZE = 0.02)
_SIZE = 0.02
WHEEL_R = 27 * _SIZE
WHEEL_W = 14 * _SIZE
HULL_RGB = (204, 0, 0)  # int(0.8 * 255)
WHEEL_RGB = (0, 0, 0)
WHEEL_WHITE_RGB = (77, 77, 77)

MAX_VERTS = 8

#: frames with t below this (the first 10 of the zoom-in, when the whole track is a few pixels
#: wide) are drawn with ``supersample_zoom``; from t = 0.2 on 4 × 3 samples stay within 0.2 grey
#: levels of Gymnasium per frame (measured)
ZOOM_SUPERSAMPLE_T = 0.2

#: pygame's smoothscale truncates in both of its passes: a box mean m comes out as
#: floor(m - 1.5) (a uniform v as v - 2), measured on its SSE2 backend
SHRINK_BIAS = 1.5


@nb.njit(cache=True, inline="always")
def _palette_index(palette, n_palette, r, g, b):
    for k in range(n_palette[0]):
        if palette[k, 0] == r and palette[k, 1] == g and palette[k, 2] == b:
            return k
    k = n_palette[0]
    if k >= palette.shape[0]:  # palette full: nearest existing colour (never happens with Gymnasium's colours)
        best, bd = 0, 1 << 30
        for q in range(palette.shape[0]):
            d = abs(palette[q, 0] - r) + abs(palette[q, 1] - g) + abs(palette[q, 2] - b)
            if d < bd:
                best, bd = q, d
        return best
    palette[k, 0] = r
    palette[k, 1] = g
    palette[k, 2] = b
    n_palette[0] = k + 1
    return k


@nb.njit(cache=True)
def _fill(canvas, px, py, n, idx, grow, kx, ky):
    """Fill a convex polygon with integer (truncated) source vertices ``px, py`` (unflipped).

    Sample (row rr, column cc) of the canvas stands for the flipped source point
    x = (cc + 0.5) * 1000 / (96 kx), y = (rr + 0.5) * 800 / (96 ky); in the unflipped surface's
    pixel-centred coordinates it is X = x - 0.5, Y = 799.5 - y. pygame fills rows
    miny..maxy and, on each row, the span between the edges (both ends included); here a
    sample is filled when Y lies within ``grow`` of [miny, maxy] and X within ``grow`` of the
    span at Y (clamped to [miny, maxy]).
    """
    rows, cols = canvas.shape
    miny = py[0]
    maxy = py[0]
    minx = px[0]
    maxx = px[0]
    for k in range(1, n):
        miny = min(miny, py[k])
        maxy = max(maxy, py[k])
        minx = min(minx, px[k])
        maxx = max(maxx, px[k])
    fy = SRC_H / (OUT * ky)  # source pixels per sample row
    fx = SRC_W / (OUT * kx)
    # sample rows whose Y is in [miny - grow, maxy + grow]: y = 799.5 - Y in [799.5 - maxy - grow, 799.5 - miny + grow]
    y_lo = 799.5 - maxy - grow
    y_hi = 799.5 - miny + grow
    r0 = max(0, int(math.ceil(y_lo / fy - 0.5)))
    r1 = min(rows - 1, int(math.floor(y_hi / fy - 0.5)))
    if r0 > r1:
        return
    x_lo = minx - grow + 0.5
    x_hi = maxx + grow + 0.5
    if x_hi < 0.0 or x_lo / fx - 0.5 > cols - 1:
        return
    for rr in range(r0, r1 + 1):
        yc = 799.5 - (rr + 0.5) * fy
        if yc < miny:
            yc = miny
        elif yc > maxy:
            yc = maxy
        xl = 1e30
        xr = -1e30
        for k in range(n):
            xa = px[k]
            ya = py[k]
            k2 = k + 1 if k + 1 < n else 0
            xb = px[k2]
            yb = py[k2]
            if (ya <= yc <= yb) or (yb <= yc <= ya):
                if ya == yb:
                    x1 = min(xa, xb)
                    x2 = max(xa, xb)
                else:
                    x1 = xa + (yc - ya) * (xb - xa) / (yb - ya)
                    x2 = x1
                if x1 < xl:
                    xl = x1
                if x2 > xr:
                    xr = x2
        if xl > xr:
            continue
        c0 = max(0, int(math.ceil((xl - grow + 0.5) / fx - 0.5)))
        c1 = min(cols - 1, int(math.floor((xr + grow + 0.5) / fx - 0.5)))
        for cc in range(c0, c1 + 1):
            canvas[rr, cc] = idx


@nb.njit(cache=True)
def _draw_poly(canvas, palette, n_palette, wx, wy, n, cos_a, sin_a, zoom, tx, ty, r, g, b, grow, kx, ky, cull, px, py):
    """Transform world vertices as Gymnasium does (rotate, zoom, translate, truncate), then fill."""
    for k in range(n):
        x = wx[k] * cos_a - wy[k] * sin_a
        y = wx[k] * sin_a + wy[k] * cos_a
        px[k] = math.floor(x * zoom + tx)
        py[k] = math.floor(y * zoom + ty)
    if cull:
        # cheap rejection: the polygon's box misses the scene part of the surface
        mnx = px[0]
        mxx = px[0]
        mny = py[0]
        mxy = py[0]
        for k in range(1, n):
            mnx = min(mnx, px[k])
            mxx = max(mxx, px[k])
            mny = min(mny, py[k])
            mxy = max(mxy, py[k])
        if mxx < -2 or mnx > SRC_W + 2 or mxy < SRC_H - BAR_TOP - 2 or mny > SRC_H + 2:
            return
    idx = _palette_index(palette, n_palette, r, g, b)
    _fill(canvas, px, py, n, idx, grow, kx, ky)


@nb.njit(cache=True)
def _downsample(canvas, words, palette, out, kx, ky):
    """Each output pixel: the mean of its kx × ky samples, as smoothscale's truncations round it.

    ``words`` is the canvas seen as uint32 (kx a multiple of 4): a pixel whose words are all one
    repeated byte is uniform and takes its colour directly; the others sum their samples.
    """
    rows = canvas.shape[0] // ky
    wpp = kx // 4  # words per pixel per sample row
    inv = 1.0 / (kx * ky)
    for i in range(rows):
        for j in range(OUT):
            w0 = words[i * ky, j * wpp]
            same = (w0 & 0xFF) * 0x01010101 == w0
            if same:
                for a in range(ky):
                    for c in range(wpp):
                        if words[i * ky + a, j * wpp + c] != w0:
                            same = False
            if same:
                f = w0 & 0xFF
                out[i, j, 0] = max(palette[f, 0] - 2, 0)
                out[i, j, 1] = max(palette[f, 1] - 2, 0)
                out[i, j, 2] = max(palette[f, 2] - 2, 0)
                continue
            s0 = 0
            s1 = 0
            s2 = 0
            for a in range(ky):
                for c in range(kx):
                    q = canvas[i * ky + a, j * kx + c]
                    s0 += palette[q, 0]
                    s1 += palette[q, 1]
                    s2 += palette[q, 2]
            out[i, j, 0] = np.uint8(max(math.floor(s0 * inv - SHRINK_BIAS), 0.0))
            out[i, j, 1] = np.uint8(max(math.floor(s1 * inv - SHRINK_BIAS), 0.0))
            out[i, j, 2] = np.uint8(max(math.floor(s2 * inv - SHRINK_BIAS), 0.0))


@nb.njit(cache=True, inline="always")
def _overlap(a0, a1, b0, b1):
    lo = max(a0, b0)
    hi = min(a1, b1)
    return hi - lo if hi > lo else 0.0


@nb.njit(cache=True)
def _bar(out, rects, n_rects, text_contrib):
    """The indicator bar (output rows 84..95): integer pixel rectangles in painter's order.

    ``rects[k] = (x0, x1, y0, y1, r, g, b)``: source pixels x0..x1, y0..y1 (both included,
    flipped surface, rows 700..799), already clipped. The picture is cut into the cells
    between all rectangle edges; each cell takes the colour of the last rectangle over it and
    adds its box average to the output pixels it meets; ``text_contrib`` (12 × 96 × 3) is the
    score text's own box average, added last.
    """
    nb_x = 2 + 2 * n_rects
    xs = np.empty(nb_x)
    ys = np.empty(nb_x)
    xs[0] = 0.0
    xs[1] = SRC_W
    ys[0] = BAR_TOP
    ys[1] = SRC_H
    for k in range(n_rects):
        xs[2 + 2 * k] = rects[k, 0]
        xs[3 + 2 * k] = rects[k, 1] + 1
        ys[2 + 2 * k] = rects[k, 2]
        ys[3 + 2 * k] = rects[k, 3] + 1
    xs = np.unique(xs)
    ys = np.unique(ys)
    acc = text_contrib.copy()
    wpx = SRC_W / OUT  # source columns per output column
    wpy = SRC_H / OUT
    for a in range(xs.shape[0] - 1):
        cx0 = xs[a]
        cx1 = xs[a + 1]
        if cx0 >= SRC_W or cx1 <= 0:
            continue
        for b in range(ys.shape[0] - 1):
            cy0 = ys[b]
            cy1 = ys[b + 1]
            if cy0 >= SRC_H or cy1 <= BAR_TOP:
                continue
            col = -1
            for k in range(n_rects):
                if rects[k, 0] <= cx0 and cx1 <= rects[k, 1] + 1 and rects[k, 2] <= cy0 and cy1 <= rects[k, 3] + 1:
                    col = k
            if col < 0:
                continue
            rr = rects[col, 4]
            gg = rects[col, 5]
            bb = rects[col, 6]
            if rr == 0 and gg == 0 and bb == 0:
                continue
            j0 = int(cx0 / wpx)
            j1 = min(OUT - 1, int(cx1 / wpx))
            i0 = int(cy0 / wpy)
            i1 = min(OUT - 1, int(cy1 / wpy))
            for i in range(i0, i1 + 1):
                wy = _overlap(cy0, cy1, i * wpy, (i + 1) * wpy) / wpy
                if wy <= 0.0:
                    continue
                for j in range(j0, j1 + 1):
                    w = wy * _overlap(cx0, cx1, j * wpx, (j + 1) * wpx) / wpx
                    acc[i - SCENE_ROWS, j, 0] += w * rr
                    acc[i - SCENE_ROWS, j, 1] += w * gg
                    acc[i - SCENE_ROWS, j, 2] += w * bb
    for i in range(OUT - SCENE_ROWS):
        for j in range(OUT):
            for ch in range(3):
                v = math.floor(acc[i, j, ch] - SHRINK_BIAS)
                out[SCENE_ROWS + i, j, ch] = np.uint8(min(255.0, max(0.0, v)))


@nb.njit(cache=True)
def _wheel_stripe(phase, cs, sn, wx0, wy0, out_x, out_y):
    """Gymnasium's grey stripe of a wheel (world coordinates); False when it is not drawn."""
    a1 = phase
    a2 = phase + 1.2
    s1 = math.sin(a1)
    s2 = math.sin(a2)
    c1 = math.cos(a1)
    c2 = math.cos(a2)
    if s1 > 0 and s2 > 0:
        return False
    if s1 > 0:
        c1 = np.sign(c1)
    if s2 > 0:
        c2 = np.sign(c2)
    lx = (-WHEEL_W, WHEEL_W, WHEEL_W, -WHEEL_W)
    ly = (WHEEL_R * c1, WHEEL_R * c1, WHEEL_R * c2, WHEEL_R * c2)
    for k in range(4):
        out_x[k] = wx0 + cs * lx[k] - sn * ly[k]
        out_y[k] = wy0 + sn * lx[k] + cs * ly[k]
    return True


@nb.njit(cache=True)
def _render_one(out, canvas, words, palette, n_palette,
                poly_x, poly_y, poly_n, poly_rgb, poly_aa, poly_c,
                car_x, car_y, car_n, car_body,
                bodies, phases, zoom, angle, cx, cy,
                rects, n_rects, text_contrib, kx, ky, grow_aa, grow_plain):
    palette[0, 0] = 0
    palette[0, 1] = 0
    palette[0, 2] = 0
    n_palette[0] = 1
    cos_a = math.cos(angle)
    sin_a = math.sin(angle)
    # trans = Vector2(-car * zoom).rotate_rad(angle) + (W/2, H/4)
    sx = -cx * zoom
    sy = -cy * zoom
    tx = SRC_W / 2 + (sx * cos_a - sy * sin_a)
    ty = SRC_H / 4 + (sx * sin_a + sy * cos_a)
    # the background field (polygon 0) usually covers the whole scene: then start from its colour
    covered = True
    for X, Y in ((-2.0, SRC_H - BAR_TOP - 2.0), (SRC_W + 2.0, SRC_H - BAR_TOP - 2.0), (-2.0, SRC_H + 2.0),
                 (SRC_W + 2.0, SRC_H + 2.0)):
        u = (X - tx) / zoom
        v = (Y - ty) / zoom
        wx_ = u * cos_a + v * sin_a  # rotate back by -angle
        wy_ = -u * sin_a + v * cos_a
        if not (poly_x[0, 2] + 1.0 < wx_ < poly_x[0, 0] - 1.0 and poly_y[0, 1] + 1.0 < wy_ < poly_y[0, 0] - 1.0):
            covered = False
    first = 0
    if covered:
        canvas[:, :] = _palette_index(palette, n_palette, poly_rgb[0, 0], poly_rgb[0, 1], poly_rgb[0, 2])
        first = 1
    else:
        canvas[:, :] = 0
    px = np.empty(MAX_VERTS)
    py = np.empty(MAX_VERTS)
    view = 800.0 / zoom + 1.0  # world radius around the car that the surface can show
    for p in range(first, poly_n.shape[0]):
        dx = poly_c[p, 0] - cx
        dy = poly_c[p, 1] - cy
        reach = view + poly_c[p, 2]
        if dx * dx + dy * dy > reach * reach:
            continue
        grow = grow_aa if poly_aa[p] else grow_plain
        _draw_poly(canvas, palette, n_palette, poly_x[p], poly_y[p], poly_n[p], cos_a, sin_a, zoom, tx, ty,
                   poly_rgb[p, 0], poly_rgb[p, 1], poly_rgb[p, 2], grow, kx, ky, p > 0, px, py)
    # the car: for each body in Gymnasium's drawlist (4 wheels, then the hull) its fixtures
    wx = np.empty(MAX_VERTS)
    wy = np.empty(MAX_VERTS)
    sx_ = np.empty(4)
    sy_ = np.empty(4)
    for f in range(car_n.shape[0]):
        bi = car_body[f]
        bx = bodies[bi, 0]
        by = bodies[bi, 1]
        cs = math.cos(bodies[bi, 2])
        sn = math.sin(bodies[bi, 2])
        n = car_n[f]
        for k in range(n):
            wx[k] = bx + cs * car_x[f, k] - sn * car_y[f, k]
            wy[k] = by + sn * car_x[f, k] + cs * car_y[f, k]
        if bi < 4:
            r, g, b = WHEEL_RGB
        else:
            r, g, b = HULL_RGB
        _draw_poly(canvas, palette, n_palette, wx, wy, n, cos_a, sin_a, zoom, tx, ty, r, g, b, grow_plain, kx, ky, True, px, py)
        if bi < 4 and _wheel_stripe(phases[bi], cs, sn, bx, by, sx_, sy_):
            r, g, b = WHEEL_WHITE_RGB
            _draw_poly(canvas, palette, n_palette, sx_, sy_, 4, cos_a, sin_a, zoom, tx, ty, r, g, b, grow_plain,
                       kx, ky, True, px, py)
    _downsample(canvas, words, palette, out, kx, ky)
    _bar(out, rects, n_rects, text_contrib)


# ---------------------------------------------------------------------------------------------
# Python side: the arrays of one environment's picture, the bar and the score text
# ---------------------------------------------------------------------------------------------

PLAYFIELD = 2000 / 6.0
GRASS_DIM = PLAYFIELD / 20.0
MAX_RECTS = 8


def _static_polygons() -> list[list[tuple[float, float]]]:
    """Gymnasium's background field and its 400 grass squares (world coordinates), in drawing order."""
    b = PLAYFIELD
    polys = [[(b, b), (b, -b), (-b, -b), (-b, b)]]
    for x in range(-20, 20, 2):
        for y in range(-20, 20, 2):
            polys.append([(GRASS_DIM * x + GRASS_DIM, GRASS_DIM * y + 0), (GRASS_DIM * x + 0, GRASS_DIM * y + 0),
                          (GRASS_DIM * x + 0, GRASS_DIM * y + GRASS_DIM),
                          (GRASS_DIM * x + GRASS_DIM, GRASS_DIM * y + GRASS_DIM)])
    return polys


_STATIC = _static_polygons()


def _box_weights(n_src: int, n_out: int) -> np.ndarray:
    """``W[j, q]``: the share of source pixel q in output pixel j of a box (area) shrink."""
    width = n_src / n_out
    w = np.zeros((n_out, n_src))
    for j in range(n_out):
        lo, hi = j * width, (j + 1) * width
        for q in range(int(lo), min(n_src, int(math.ceil(hi)))):
            w[j, q] = max(0.0, min(hi, q + 1) - max(lo, q)) / width
    return w


_WX = _box_weights(SRC_W, OUT)  # 96 × 1000
_WY_BAR = _box_weights(SRC_H, OUT)[SCENE_ROWS:, BAR_TOP:]  # 12 × 100


class ScoreText:
    """The box average of Gymnasium's score text, rendered once per string with pygame's own font."""

    def __init__(self, max_cached: int = 20_000):
        self._cache: dict[str, tuple[np.ndarray, tuple[int, int, int, int]]] = {}
        self._font = None
        self._max = max_cached

    def __call__(self, reward: float) -> tuple[np.ndarray, tuple[int, int, int, int]]:
        s = f"{reward:04.0f}"
        hit = self._cache.get(s)
        if hit is None:
            hit = self._render(s)
            if len(self._cache) >= self._max:
                self._cache.clear()
            self._cache[s] = hit
        return hit

    def _render(self, s: str):
        import pygame

        if self._font is None:
            pygame.font.init()
            self._font = pygame.font.Font(pygame.font.get_default_font(), 42)
        surf = self._font.render(s, True, (255, 255, 255), (0, 0, 0))
        w, h = surf.get_size()
        rect = surf.get_rect()
        rect.center = (60, int(SRC_H - SRC_H * 2.5 / 40.0))
        img = pygame.surfarray.array3d(surf).transpose(1, 0, 2).astype(np.float64)  # h × w × 3
        x0, y0 = rect.x, rect.y
        xa, xb = max(0, x0), min(SRC_W, x0 + w)
        ya, yb = max(BAR_TOP, y0), min(SRC_H, y0 + h)
        part = img[ya - y0:yb - y0, xa - x0:xb - x0]  # the visible part of the text
        wy = _WY_BAR[:, ya - BAR_TOP:yb - BAR_TOP]
        wx = _WX[:, xa:xb]
        contrib = np.stack([wy @ part[:, :, c] @ wx.T for c in range(3)], axis=-1)
        return np.ascontiguousarray(contrib), (xa, xb - 1, ya, yb - 1)


def bar_rects(car, reward_rect) -> tuple[np.ndarray, int]:
    """The indicator rectangles of Gymnasium's ``_render_indicators``, as pygame fills them.

    Each is ``(x0, x1, y0, y1, r, g, b)`` in whole source pixels, both ends included (pygame
    truncates the vertices and fills inclusive spans), clipped to the surface; the score
    text's black box comes last.
    """
    W, H = SRC_W, SRC_H
    s, h = W / 40.0, H / 40.0
    out = np.zeros((MAX_RECTS, 7))
    n = 0

    def add(xa, xb, ya, yb, color):
        nonlocal n
        x0, x1 = math.floor(min(xa, xb)), math.floor(max(xa, xb))
        y0, y1 = math.floor(min(ya, yb)), math.floor(max(ya, yb))
        x0, x1 = max(x0, 0), min(x1, W - 1)
        y0, y1 = max(y0, 0), min(y1, H - 1)
        if x0 > x1 or y0 > y1:
            return
        out[n] = (x0, x1, y0, y1, *color)
        n += 1

    def vertical(place, val, color, value):
        if abs(value) > 1e-4:
            add(place * s, (place + 1) * s, H - (h + h * val), H - h, color)

    def horiz(place, val, color, value):
        if abs(value) > 1e-4:
            add(place * s, (place + val) * s, H - 4 * h, H - 2 * h, color)

    hull = car.hull
    v = hull.linearVelocity
    speed = math.sqrt(v[0] * v[0] + v[1] * v[1])
    vertical(5, 0.02 * speed, (255, 255, 255), speed)
    wheels = car.wheels
    for k, color in ((0, (0, 0, 255)), (1, (0, 0, 255)), (2, (51, 0, 255)), (3, (51, 0, 255))):
        om = wheels[k].omega
        vertical(7 + k, 0.01 * om, color, om)
    ja = wheels[0].joint.angle
    horiz(20, -10.0 * ja, (0, 255, 0), ja)
    av = hull.angularVelocity
    horiz(30, -0.8 * av, (255, 0, 0), av)
    x0, x1, y0, y1 = reward_rect
    out[n] = (x0, x1, y0, y1, 0, 0, 0)
    n += 1
    return out, n


def car_shapes(car) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The car's fixtures in Gymnasium's drawing order (4 wheels, then the hull): local vertices and body index."""
    bodies = list(car.wheels) + [car.hull]
    xs, ys, ns, which = [], [], [], []
    for bi, body in enumerate(bodies):
        for f in body.fixtures:
            verts = list(f.shape.vertices)
            x = np.zeros(MAX_VERTS)
            y = np.zeros(MAX_VERTS)
            x[:len(verts)] = [p[0] for p in verts]
            y[:len(verts)] = [p[1] for p in verts]
            xs.append(x)
            ys.append(y)
            ns.append(len(verts))
            which.append(bi)
    return np.array(xs), np.array(ys), np.array(ns, dtype=np.int64), np.array(which, dtype=np.int64)


class TrackPicture:
    """The polygons of one track (field, grass, road and kerbs) as arrays, in drawing order.

    ``colors`` (float, one row per road polygon) is shared with the environment's tiles, whose
    colour Gymnasium's contact listener changes in place when the car touches them.
    """

    def __init__(self, road_poly, bg_color, grass_color):
        polys = _STATIC + [list(p) for p, _ in road_poly]
        n = len(polys)
        self.x = np.zeros((n, MAX_VERTS))
        self.y = np.zeros((n, MAX_VERTS))
        self.n = np.zeros(n, dtype=np.int64)
        for k, p in enumerate(polys):
            self.n[k] = len(p)
            self.x[k, :len(p)] = [v[0] for v in p]
            self.y[k, :len(p)] = [v[1] for v in p]
        self.rgb = np.zeros((n, 3), dtype=np.int64)
        self.rgb[0] = [int(c) for c in bg_color]
        self.rgb[1:len(_STATIC)] = [int(c) for c in grass_color]
        self.n_static = len(_STATIC)
        self.aa = np.ones(n, dtype=np.bool_)
        # centre and radius (world) of each polygon, to skip those out of view
        self.c = np.zeros((n, 3))
        for k in range(n):
            m = self.n[k]
            cx, cy = self.x[k, :m].mean(), self.y[k, :m].mean()
            self.c[k] = cx, cy, np.hypot(self.x[k, :m] - cx, self.y[k, :m] - cy).max()
        self.colors = np.array([np.asarray(c, dtype=np.float64) for _, c in road_poly]).reshape(-1, 3)

    def current_rgb(self) -> np.ndarray:
        self.rgb[self.n_static:] = self.colors  # int() of Gymnasium's float colours (all ≥ 0: truncation)
        return self.rgb


class Renderer:
    """Scratch buffers and cached text for drawing ``state_pixels`` frames.

    ``supersample``: samples per output pixel along each axis once the camera has zoomed in;
    ``supersample_zoom``: the same for the first frames of Gymnasium's zoom-in (t <
    :data:`ZOOM_SUPERSAMPLE_T`), whose tiny, many polygons need more samples to stay as close.
    """

    def __init__(self, supersample: int = 3, supersample_zoom: int = 6):
        for k in (supersample, supersample_zoom):
            if not 1 <= k <= 16:
                raise ValueError(f"supersample must be between 1 and 16, got {k}")
        self.k = int(supersample)
        self.k_zoom = int(supersample_zoom)
        # kx: the smallest multiple of 4 at least k (the canvas is read four samples at a time)
        self.kx = 4 * -(-self.k // 4)
        self.kx_zoom = 4 * -(-self.k_zoom // 4)
        self.canvas = np.zeros((SCENE_ROWS * self.k, OUT * self.kx), dtype=np.uint8)
        self.canvas_zoom = np.zeros((SCENE_ROWS * self.k_zoom, OUT * self.kx_zoom), dtype=np.uint8)
        self.words = self.canvas.view(np.uint32)
        self.words_zoom = self.canvas_zoom.view(np.uint32)
        self.palette = np.zeros((255, 3), dtype=np.int64)
        self.n_palette = np.zeros(1, dtype=np.int64)
        self.text = ScoreText()
        self.grow_aa = GROW_AA
        self.grow_plain = GROW_PLAIN

    def frame_arrays(self, env):
        car = env.car
        hull = car.hull
        bodies = np.empty((5, 3))
        phases = np.empty(4)
        for k, w in enumerate(car.wheels):
            p = w.position
            bodies[k] = (p[0], p[1], w.angle)
            phases[k] = w.phase
        p = hull.position
        bodies[4] = (p[0], p[1], hull.angle)
        zoom = 0.1 * 6.0 * max(1 - env.t, 0) + 2.7 * 6.0 * min(env.t, 1)
        cam = (zoom, -hull.angle, p[0], p[1], env.t)
        contrib, text_rect = self.text(env.reward)
        rects, n_rects = bar_rects(car, text_rect)
        return bodies, phases, cam, rects, n_rects, contrib

    def draw(self, env, picture: TrackPicture, car_arrays, out: np.ndarray | None = None) -> np.ndarray:
        if out is None:
            out = np.empty((OUT, OUT, 3), dtype=np.uint8)
        bodies, phases, cam, rects, n_rects, contrib = self.frame_arrays(env)
        cx, cy, cn, cb = car_arrays
        zoom_in = cam[4] < ZOOM_SUPERSAMPLE_T
        if zoom_in:
            canvas, words, kx, ky = self.canvas_zoom, self.words_zoom, self.kx_zoom, self.k_zoom
        else:
            canvas, words, kx, ky = self.canvas, self.words, self.kx, self.k
        _render_one(out, canvas, words, self.palette, self.n_palette,
                    picture.x, picture.y, picture.n, picture.current_rgb(), picture.aa, picture.c,
                    cx, cy, cn, cb, bodies, phases, cam[0], cam[1], cam[2], cam[3],
                    rects, n_rects, contrib, kx, ky, self.grow_aa, self.grow_plain)
        return out
