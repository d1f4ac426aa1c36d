"""What a frame shows besides the scene: trails, colour by a quantity with its legend bar,
a HUD (simulated time, scale bar) and arrows on chosen particles ([render] trails,
color_by, colormap, color_range, hud, vectors).

Trails and arrows are 3D lines drawn by the renderer (depth-tested, one `lines` call
each); the legend and the HUD are 2D, drawn with Pillow onto the finished picture.
A Movie keeps one `Overlays`, since trails, the automatic colour range and force
arrows (f = m·Δv/Δt) need the frames before.
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from ..errors import SceneError

QUANTITIES = {"speed": "speed [m/s]", "age": "age [s]", "height": "height [m]", "temperature": "temperature [K]"}
"""color_by quantity → the legend's label (with units)"""
AUTO_FRAMES = 10
"""an automatic colour range is the union of the first AUTO_FRAMES frames' values, then fixed"""
ARROW_COLOR = {"velocity": (1.0, 0.85, 0.2), "force": (1.0, 0.35, 0.3)}
HUD_COLOR = (235, 235, 235)
LEGEND_W, LEGEND_MARGIN = 16, 12
"""legend bar width and the margin to the picture's right edge [px]"""


def quantity(name: str, frame: dict) -> np.ndarray:
    """The colour-by quantity per slot, (N,) float64: speed |v| [m/s], age [s], height x_y [m],
    temperature [K] (0 where a run does not record age or temperature)."""
    n = len(frame["x"])
    if name == "speed":
        return np.linalg.norm(np.asarray(frame["v"], np.float64), axis=1)
    if name == "height":
        return np.asarray(frame["x"][:, 1], np.float64)
    return np.asarray(frame.get(name, np.zeros(n)), np.float64)


@lru_cache(maxsize=8)
def colormap(name: str):
    """matplotlib's colormap `name` (a Colormap: values in [0, 1] → RGBA)."""
    import matplotlib

    return matplotlib.colormaps[name]


def map_colors(values: np.ndarray, lo: float, hi: float, name: str) -> np.ndarray:
    """RGB (N, 3) float32 of `values` (N,) through colormap `name` at s = (q − lo) / (hi − lo),
    clipped to [0, 1] (s = 1: the colormap's top colour, s = 0: its bottom one)."""
    s = np.clip((np.asarray(values, np.float64) - lo) / (hi - lo), 0.0, 1.0)
    return colormap(name)(np.nan_to_num(s))[:, :3].astype(np.float32)


def round_length(metres: float) -> float:
    """The largest 1, 2 or 5 × 10^k [m] not above `metres` (> 0)."""
    k = math.floor(math.log10(metres))
    for m in (5, 2, 1):
        if m * 10.0 ** k <= metres * (1 + 1e-9):
            return m * 10.0 ** k
    return 10.0 ** k


def length_words(metres: float) -> str:
    """'1 m', '20 cm', '5 mm', '2 km': a round length in the unit that reads best."""
    for unit, size in (("km", 1e3), ("m", 1.0), ("cm", 1e-2), ("mm", 1e-3)):
        if metres >= size * (1 - 1e-9):
            return f"{metres / size:.3g} {unit}"
    return f"{metres:.3g} m"


def scale_bar(camera, width: int, height: int) -> tuple[float, float]:
    """(L [m], its length [px]) of a scale bar at the look-at distance d: one metre there spans
    f / d pixels (f = (H/2) / tan(fov/2), the focal length [px]); L is the round length
    (round_length) nearest below a fifth of the picture's width."""
    d = float(np.linalg.norm(np.subtract(camera.lookat, camera.position)))
    px_per_m = camera.focal_px(height) / d
    length = round_length(0.2 * width / px_per_m)
    return length, length * px_per_m


@lru_cache(maxsize=4)
def font(size: int):
    """DejaVu Sans at `size` px: the copy matplotlib ships (so every machine draws the same
    text), else Pillow's bundled font."""
    from matplotlib import font_manager
    from PIL import ImageFont

    try:
        return ImageFont.truetype(font_manager.findfont("DejaVu Sans", fallback_to_default=True), size)
    except OSError:
        return ImageFont.load_default(size=size)


def text_lines(image: np.ndarray, lines: list, at=(None, None), size: int | None = None,
               color=(235, 235, 235)) -> np.ndarray:
    """The picture (H, W, 3) uint8 with lines of text from pixel `at` (default: the top-left
    margin), each a string in `color` (0–255 RGB) or a (text, RGB in [0, 1]) pair, with a
    black shadow so it reads on any background; `size` px (default H/32, at least 9)."""
    from PIL import Image, ImageDraw

    pil = Image.fromarray(image)
    draw = ImageDraw.Draw(pil)
    h = image.shape[0]
    size = size or max(9, h // 32)
    face, margin = font(size), max(4, h // 60)
    x0, y0 = at[0] if at[0] is not None else margin, at[1] if at[1] is not None else margin
    for k, line in enumerate(lines):
        text, fill = (line, tuple(color)) if isinstance(line, str) else (line[0], tuple(int(255 * c) for c in line[1]))
        y = y0 + k * round(size * 1.35)
        draw.text((x0 + 1, y + 1), text, fill=(0, 0, 0), font=face)
        draw.text((x0, y), text, fill=fill, font=face)
    return np.asarray(pil)


class Overlays:
    """The [render] overlays of one video, for `n` particle slots; `mass` (N,) [kg] is
    needed for force arrows only. Call `colors`, `draw_scene` (before end_frame),
    `draw_image` (after it) and then `advance` once per movie frame."""

    def __init__(self, spec, n: int, mass: np.ndarray | None = None):
        self.spec, self.n = spec, n
        self.range = None if spec.color_range is None else tuple(float(c) for c in spec.color_range)
        """the colour range [lo, hi] in the quantity's units (fixed once known)"""
        self.seen = 0
        """frames that have widened an automatic colour range"""
        self.ring = None
        """the last trails + 1 frames' positions [m], (trails + 1, N, 3); slot k % len is frame k"""
        self.ring_alive = self.ring_ok = None
        """(trails + 1, N) bool each: alive; alive and joined to the frame before (alive then, and
        its age has not gone down: not reborn)"""
        self.buffers = None
        """segment starts, ends and colours, (trails · N, 3) float32 each, reused every frame"""
        self.frames = 0
        self.prev = None
        """(t [s], v (P, 3) [m/s]) of the arrowed particles in the frame before (force arrows)"""
        self.picks = None
        self.mass = None
        v = spec.vectors
        if v is not None:
            self.picks = np.asarray(v.particles, np.intp)
            if self.picks.max() >= n:
                raise SceneError(("render", "vectors", "particles"),
                                 f"particle {int(self.picks.max())} does not exist (there are {n} slots)")
            if v.quantity == "force":
                if mass is None:
                    raise SceneError(("render", "vectors", "quantity"),
                                     '"force" needs the particles\' masses, which this trajectory does not hold')
                self.mass = np.asarray(mass, np.float64)[self.picks]

    # --- colours ---------------------------------------------------------
    def colors(self, frame: dict, color: np.ndarray, alive: np.ndarray) -> np.ndarray:
        """The particles' colours (N, 3): `color` unchanged without color_by, else the
        colormap's colour of the quantity (map_colors) over the colour range."""
        if self.spec.color_by is None:
            return color
        q = quantity(self.spec.color_by, frame)
        if self.spec.color_range is None and (self.seen < AUTO_FRAMES or self.range[0] == self.range[1]):
            live = q[alive & np.isfinite(q)]
            if len(live):
                lo, hi = float(live.min()), float(live.max())
                self.range = (lo, hi) if self.range is None else (min(lo, self.range[0]), max(hi, self.range[1]))
                self.seen += 1
        if self.range is None:
            return color
        lo, hi = self.range
        if hi == lo:  # one value so far: it is the middle colour
            lo, hi = lo - 0.5, hi + 0.5
        return map_colors(q, lo, hi, self.spec.colormap)

    # --- 3D: trails and arrows --------------------------------------------
    def draw_scene(self, renderer, frame: dict, alive: np.ndarray, color: np.ndarray, background,
                   t: float | None = None) -> None:
        """Trails (the last `trails` frames' positions as lines fading from `color` (N, 3) to the
        background, broken where a slot died or was reborn) and arrows, into the open frame
        (`t` [s]: the frame's simulated time, for force arrows)."""
        spec = self.spec
        if spec.trails:
            self._push(frame, alive)
            self._draw_trails(renderer, color, background)
        if spec.vectors is not None:
            self._draw_arrows(renderer, frame, alive, t)

    def _push(self, frame: dict, alive: np.ndarray) -> None:
        size = self.spec.trails + 1
        x = np.asarray(frame["x"], np.float32)
        if self.ring is None:
            self.ring = np.zeros((size, self.n, 3), np.float32)
            self.ring_ok = np.zeros((size, self.n), bool)
            self.ring_alive = np.zeros((size, self.n), bool)
            self.ages = np.zeros((size, self.n), np.float32)
        k = self.frames % size
        age = np.asarray(frame["age"], np.float32) if "age" in frame else None
        ok = alive & self.ring_alive[(k - 1) % size] if self.frames else np.zeros(self.n, bool)
        if age is not None:
            if self.frames:
                ok &= age >= self.ages[(k - 1) % size]  # the age went down: the slot was reborn
            self.ages[k] = age
        self.ring[k], self.ring_ok[k], self.ring_alive[k] = x, ok, alive

    def _draw_trails(self, renderer, color: np.ndarray, background) -> None:
        """Segment j (j = 1 … trails, 1 = the newest) joins frames k − j and k − j + 1, drawn
        where the particle lived in both and was not reborn in between, and in every newer segment, coloured
        c = bg + (1 − (j − 1) / trails) · (colour − bg): the particle's colour fading out."""
        size = self.spec.trails + 1
        newest = self.frames % size
        count = min(self.frames, size - 1)
        bg = np.asarray(background, np.float32)
        diff = np.broadcast_to(np.asarray(color, np.float32), (self.n, 3)) - bg
        if self.buffers is None:  # kept between frames: no fresh 3 × 36 MB per frame at 100k particles
            self.buffers = tuple(np.empty((self.spec.trails * self.n, 3), np.float32) for _ in range(3))
        a, b, c = self.buffers
        ok, m = np.ones(self.n, bool), 0  # a trail ends at the first break back in time
        for j in range(1, count + 1):
            head, tail = (newest - j + 1) % size, (newest - j) % size
            ok &= self.ring_ok[head]
            idx = slice(None) if ok.all() else np.flatnonzero(ok)
            k = self.n if isinstance(idx, slice) else len(idx)
            if not k:
                break
            fade = 1.0 - (j - 1) / self.spec.trails
            a[m:m + k], b[m:m + k] = self.ring[tail][idx], self.ring[head][idx]
            np.multiply(diff[idx], np.float32(fade), out=c[m:m + k])
            c[m:m + k] += bg
            m += k
        if m:
            renderer.lines(a[:m], b[:m], color=c[:m])

    def _draw_arrows(self, renderer, frame: dict, alive: np.ndarray, t: float | None) -> None:
        """Arrows from x to x + scale · q, q = v [m/s] or f = m·Δv/Δt [N] between this frame and
        the one before (none in the first frame), with two head strokes a quarter as long."""
        spec, p = self.spec.vectors, self.picks
        v = np.asarray(frame["v"], np.float64)[p]
        if spec.quantity == "velocity":
            q = v
        elif self.prev is None or t is None or t <= self.prev[0]:
            q = None
        else:
            q = self.mass[:, None] * (v - self.prev[1]) / (t - self.prev[0])  # f = m Δv / Δt
        if t is not None:
            self.prev = (t, v)
        if q is None:
            return
        keep = alive[p] & np.isfinite(q).all(axis=1) & (np.linalg.norm(q, axis=1) > 0)
        if not keep.any():
            return
        a = np.asarray(frame["x"], np.float64)[p][keep]
        d = q[keep] * spec.scale
        b = a + d
        side = np.cross(d, np.asarray(renderer.camera.position) - b)  # head strokes in the picture's plane
        side *= (np.linalg.norm(d, axis=1, keepdims=True) * 0.12 /
                 np.maximum(np.linalg.norm(side, axis=1, keepdims=True), 1e-30))
        back = b - 0.25 * d
        starts = np.concatenate([a, b, b])
        ends = np.concatenate([b, back + side, back - side])
        renderer.lines(starts, ends, color=ARROW_COLOR[spec.quantity], width_px=2)

    # --- 2D: legend and HUD -----------------------------------------------
    def draw_image(self, image: np.ndarray, camera, t: float | None) -> np.ndarray:
        """The picture (H, W, 3) uint8 with the legend bar (color_by) and the HUD drawn in."""
        if self.spec.color_by is None and not self.spec.hud:
            return image
        from PIL import Image, ImageDraw

        pil = Image.fromarray(image)
        draw = ImageDraw.Draw(pil)
        h, w = image.shape[:2]
        size = max(10, round(h / 36))
        if self.spec.color_by is not None and self.range is not None:
            self._legend(pil, draw, w, h, size)
        if self.spec.hud:
            if t is not None:
                draw.text((LEGEND_MARGIN, LEGEND_MARGIN), f"t = {t:.2f} s", fill=HUD_COLOR, font=font(size))
            length, px = scale_bar(camera, w, h)
            x0, y0 = LEGEND_MARGIN, h - LEGEND_MARGIN - size // 2
            draw.rectangle([x0, y0 - 2, x0 + round(px) - 1, y0 + 1], fill=HUD_COLOR)
            draw.text((x0, y0 - 6), length_words(length), fill=HUD_COLOR, font=font(size), anchor="ls")
        return np.asarray(pil)

    def legend_box(self, w: int, h: int) -> tuple[int, int, int, int]:
        """The legend bar's pixels: columns x0 … x1 − 1, rows y0 (the top colour) … y1 − 1."""
        x1 = w - LEGEND_MARGIN
        y0, y1 = round(0.2 * h), round(0.8 * h)
        return x1 - LEGEND_W, y0, x1, y1

    def _legend(self, pil, draw, w: int, h: int, size: int) -> None:
        """A vertical colour bar at the right: row r of the bar shows the colormap at
        s = 1 − r / (rows − 1) (top: hi, bottom: lo), labelled hi, lo and the quantity."""
        from PIL import Image

        x0, y0, x1, y1 = self.legend_box(w, h)
        rows = y1 - y0
        s = 1.0 - np.arange(rows) / (rows - 1)
        rgb = colormap(self.spec.colormap)(s)[:, :3]
        bar = np.repeat(np.rint(rgb * 255).astype(np.uint8)[:, None, :], x1 - x0, axis=1)
        pil.paste(Image.fromarray(bar), (x0, y0))
        lo, hi = self.range
        small = font(max(9, size - 2))
        draw.text((x0 - 4, y0), f"{hi:.3g}", fill=HUD_COLOR, font=small, anchor="rt")
        draw.text((x0 - 4, y1), f"{lo:.3g}", fill=HUD_COLOR, font=small, anchor="rb")
        draw.text((x1, y0 - 6), QUANTITIES[self.spec.color_by], fill=HUD_COLOR, font=small, anchor="rb")

    def advance(self) -> None:
        """One movie frame drawn."""
        self.frames += 1

    @property
    def active(self) -> bool:
        s = self.spec
        return bool(s.trails or s.color_by or s.hud or s.vectors is not None)
