"""The renderer interface shared by the software and GGUI renderers.

A frame is immediate-mode::

    r.begin_frame(camera, background=(0.1, 0.1, 0.12))
    r.ground(height=0.0)
    r.particles(x, colors, radii)                      # opaque, lit spheres
    r.particles(sparks, colors, 0.01, blend="additive")
    r.streaks(x - v * 0.02, x, colors, 0.005, blend="additive")   # motion streaks
    r.lines(a, b, color=(1, 1, 1))
    r.mesh(vertices, triangles, color=(0.8, 0.3, 0.3), back_color=(0.3, 0.3, 0.8))
    img = r.end_frame()                                # (H, W, 3) uint8, row 0 = top

The public methods validate and normalise their inputs once, here, and hand
the renderer-specific ``_draw_*`` hooks contiguous numpy arrays.  Colours are
display RGB floats in [0, 1] (no gamma is applied; values above 1 are clipped
at the end, so additive particles may exceed 1).  Inputs may be numpy arrays
(float32 or float64, used without copying when contiguous) or Taichi fields
(copied with ``to_numpy``).
"""
from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np

from .camera import Camera

BLENDS = ("opaque", "additive", "alpha")

# Lighting shared by both renderers: a key light from the upper left behind the
# camera, given in view coordinates (right, up, towards the viewer), so every
# auto-framed scene is lit the same way; shade = colour * (AMBIENT + DIFFUSE * max(0, n.l)).
LIGHT_VIEW = np.array([-0.4, 0.6, 0.7]) / np.linalg.norm([-0.4, 0.6, 0.7])
AMBIENT, DIFFUSE = 0.25, 0.75
MOTION_BLUR_ALPHA = 0.5
"""opacity of a ball's motion tail (see Renderer.particles)"""
MOTION_BLUR_SHADE = AMBIENT + DIFFUSE * LIGHT_VIEW[2]
"""a tail's colour is the ball's × this: the lit shade at the ball's centre (normal towards the viewer)"""


def shading_options(spec) -> dict:
    """make_renderer's keywords from a [render] table (RenderSpec): shadows, aa, and the shutter
    time of motion blur, half a frame (a 180° shutter): motion_blur_s = 1 / (2 fps) [s]."""
    return dict(shadows=bool(spec.shadows), aa=int(spec.aa),
                motion_blur_s=0.5 / float(spec.fps) if spec.motion_blur else 0.0)


def light_world(camera: Camera) -> np.ndarray:
    """Unit vector towards the key light in world coordinates, (3,)."""
    right, up, forward = camera.basis()
    return LIGHT_VIEW[0] * right + LIGHT_VIEW[1] * up - LIGHT_VIEW[2] * forward


def _to_numpy(x):
    if hasattr(x, "to_numpy") and not isinstance(x, np.ndarray):
        return x.to_numpy()
    return x


def as_points(x, name: str, n: int | None = None) -> np.ndarray:
    """Contiguous float32/float64 array (N, 3); float64 is kept, anything else becomes float32."""
    a = np.asarray(_to_numpy(x))
    if a.dtype not in (np.float32, np.float64):
        a = a.astype(np.float32)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3), got {a.shape}")
    if n is not None and len(a) != n:
        raise ValueError(f"{name} must have {n} rows, got {len(a)}")
    return np.ascontiguousarray(a)


def as_per_item(x, name: str, n: int, width: int | None) -> np.ndarray:
    """One value for all items or one per item.

    Returns float32 of shape (1, width) / (n, width) for vectors (``width`` = 3
    for RGB) or (1,) / (n,) for scalars (``width`` None).  A length-1 leading
    axis means "broadcast to every item".
    """
    a = np.asarray(_to_numpy(x), dtype=np.float32)
    if width is None:
        if a.ndim == 0:
            return a.reshape(1)
        if a.shape == (n,):
            return np.ascontiguousarray(a)
        raise ValueError(f"{name} must be a scalar or have shape ({n},), got {a.shape}")
    if a.shape == (width,):
        return a.reshape(1, width)
    if a.shape == (n, width):
        return np.ascontiguousarray(a)
    raise ValueError(f"{name} must have shape ({width},) or ({n}, {width}), got {a.shape}")


@dataclass
class Ground:
    """Ground plane y = ``height`` [m]: a checkerboard of ``tile`` [m] squares alternating
    ``color`` and 0.7 × ``color``, or flat ``color`` when ``checker`` is False."""

    height: float = 0.0
    color: tuple = (0.55, 0.55, 0.55)
    checker: bool = True
    tile: float = 1.0


class Renderer(abc.ABC):
    """Draws particles, lines, meshes and a ground plane into a (height, width) RGB image."""

    name = "abstract"
    motion_blur_s = 0.0
    """shutter time [s]: > 0 draws opaque balls given velocities with motion tails"""

    def __init__(self, width: int, height: int):
        width, height = int(width), int(height)
        if width < 1 or height < 1:
            raise ValueError(f"image size must be positive, got {width}x{height}")
        self.width, self.height = width, height
        self.camera: Camera | None = None
        self._in_frame = False

    # --- public API ------------------------------------------------------
    def begin_frame(self, camera: Camera, background=(0.1, 0.1, 0.12)) -> None:
        """Start a frame seen through ``camera`` over a ``background`` RGB colour (3 floats in [0, 1])."""
        if not isinstance(camera, Camera):
            raise TypeError(f"camera must be a taichi_particles.render.Camera, got {type(camera).__name__}")
        bg = as_per_item(background, "background", 1, 3)[0]
        self.camera = camera
        self._in_frame = True
        self._begin(camera, bg)

    def particles(self, positions, colors=(0.8, 0.8, 0.8), radii=0.02, blend: str = "opaque", alpha=None,
                  velocities=None) -> None:
        """Draw spheres.

        Args:
            positions: centres [m], (N, 3).
            colors: RGB in [0, 1], (3,) or (N, 3).
            radii: sphere radii [m], scalar or (N,).
            blend: "opaque" (lit spheres, depth-tested and depth-writing),
                "additive" (fire, sparks: colour × alpha is added, soft edge,
                depth-tested against opaque geometry, no depth write) or
                "alpha" (smoke: composited over what is behind, soft edge, no
                depth write).
            alpha: opacity / intensity in [0, 1], scalar or (N,); default 1.
                Ignored for "opaque".
            velocities: [m/s], (N, 3) or None.  With ``motion_blur_s`` = s > 0, each
                opaque ball also gets a motion tail: a soft streak from x − v·s to x in
                its colour × MOTION_BLUR_SHADE at opacity MOTION_BLUR_ALPHA, drawn with
                the transparent things (the ball itself hides the tail's head).
        """
        self._check_frame("particles")
        if blend not in BLENDS:
            raise ValueError(f"blend must be one of {BLENDS}, got {blend!r}")
        pos = as_points(positions, "positions")
        n = len(pos)
        col = as_per_item(colors, "colors", n, 3)
        rad = as_per_item(radii, "radii", n, None)
        alp = as_per_item(1.0 if alpha is None else alpha, "alpha", n, None)
        if n:
            self._draw_particles(pos, col, rad, blend, alp)
        if n and velocities is not None and self.motion_blur_s > 0.0 and blend == "opaque":
            vel = as_points(velocities, "velocities", n)
            self._draw_streaks(pos - vel * self.motion_blur_s, pos, (col * MOTION_BLUR_SHADE).astype(np.float32),
                               rad, "alpha", np.full(1, MOTION_BLUR_ALPHA, np.float32))

    def streaks(self, start, end, colors=(1.0, 1.0, 1.0), radii=0.01, blend: str = "additive", alpha=None) -> None:
        """Draw soft streaks (sparks' motion trails): capsules from ``start`` to ``end``.

        Each is drawn like a transparent particle swept along the segment: at a
        pixel d px from the projected segment, where the radius projects to ρ px,
        the weight is alpha · (1 − d²/ρ²); a streak of length 0 is a disc.  Drawn
        after opaque geometry, depth-tested against it, no depth write.

        Args:
            start, end: the ends [m], (N, 3) each (for a spark: x − v·Δt and x).
            colors: RGB in [0, 1], (3,) or (N, 3).
            radii: half-widths [m], scalar or (N,).
            blend: "additive" (light adds up), "alpha" (composited like alpha
                particles) or "opaque" ("alpha" at alpha 1: the streak's core hides
                what is behind it, its edge is soft; unlit).
            alpha: opacity / intensity in [0, 1], scalar or (N,); default 1.
        """
        self._check_frame("streaks")
        if blend not in BLENDS:
            raise ValueError(f"blend must be one of {BLENDS}, got {blend!r}")
        a = as_points(start, "start")
        n = len(a)
        b = as_points(end, "end", n)
        col = as_per_item(colors, "colors", n, 3)
        rad = as_per_item(radii, "radii", n, None)
        alp = as_per_item(1.0 if alpha is None or blend == "opaque" else alpha, "alpha", n, None)
        if n:
            self._draw_streaks(a, b, col, rad, "alpha" if blend == "opaque" else blend, alp)

    def lines(self, a, b, color=(1.0, 1.0, 1.0), width_px: float = 1) -> None:
        """Draw M unlit, depth-tested segments from ``a`` [m] (M, 3) to ``b`` [m] (M, 3),
        coloured ``color`` (3,) or (M, 3), ``width_px`` pixels wide."""
        self._check_frame("lines")
        a = as_points(a, "a")
        b = as_points(b, "b", len(a))
        col = as_per_item(color, "color", len(a), 3)
        if width_px < 1:
            raise ValueError(f"width_px must be >= 1, got {width_px}")
        if len(a):
            self._draw_lines(a, b, col, int(round(width_px)))

    def mesh(self, vertices, triangles, color=(0.7, 0.7, 0.7), back_color=None) -> None:
        """Draw a lit, smooth-shaded, two-sided triangle mesh (cloth, soft-body surfaces).

        The front of triangle (a, b, c) is the side its face normal
        n_f = (x_b − x_a) × (x_c − x_a) points to: seen from there its
        vertices run counter-clockwise.  Shading is smooth (Phong: vertex normals
        interpolated across each triangle): each vertex normal is the area-weighted
        average n_v = normalise(Σ n_f) of the faces around it (|n_f| is twice
        the face's area), computed once per draw.  The side the camera sees is
        lit with its own normal (n on the front, −n on the back) by the shared
        light: colour · (AMBIENT + DIFFUSE · max(0, n · l)).

        Args:
            vertices: positions [m], (V, 3).
            triangles: vertex indices, (T, 3) integers in [0, V).
            color: the front side's RGB, (3,) or per vertex (V, 3) (interpolated).
            back_color: the back side's RGB, (3,) or per triangle (T, 3);
                None: the back shows the front's colours.
        """
        self._check_frame("mesh")
        v = as_points(vertices, "vertices")
        t = np.asarray(_to_numpy(triangles))
        if t.ndim != 2 or t.shape[1] != 3 or (t.size and not np.issubdtype(t.dtype, np.integer)):
            raise ValueError(f"triangles must be an integer array of shape (T, 3), got {t.dtype} {t.shape}")
        if t.size and (t.min() < 0 or t.max() >= len(v)):
            raise ValueError(f"triangle indices must be in [0, {len(v)}), got [{t.min()}, {t.max()}]")
        col = as_per_item(color, "color", len(v), 3)
        back = None if back_color is None else as_per_item(back_color, "back_color", len(t), 3)
        if len(t):
            self._draw_mesh(v, np.ascontiguousarray(t, dtype=np.int32), col, back)

    def ground(self, height: float = 0.0, color=(0.55, 0.55, 0.55), checker: bool = True, tile: float = 1.0) -> None:
        """Draw the ground plane y = ``height`` [m], depth-tested and lit (see :class:`Ground`)."""
        self._check_frame("ground")
        if tile <= 0:
            raise ValueError(f"tile must be positive, got {tile}")
        col = tuple(float(c) for c in as_per_item(color, "color", 1, 3)[0])
        self._draw_ground(Ground(float(height), col, bool(checker), float(tile)))

    def end_frame(self) -> np.ndarray:
        """Finish the frame; returns the picture, (height, width, 3) uint8 RGB, row 0 at the top."""
        self._check_frame("end_frame")
        self._in_frame = False
        img = self._end()
        assert img.shape == (self.height, self.width, 3) and img.dtype == np.uint8, img.shape
        return img

    def close(self) -> None:
        """Release resources (windows, buffers); the renderer is unusable afterwards."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _check_frame(self, what: str) -> None:
        if not self._in_frame:
            raise RuntimeError(f"{what}() called outside begin_frame() ... end_frame()")

    # --- hooks for renderers ---------------------------------------------
    @abc.abstractmethod
    def _begin(self, camera: Camera, background: np.ndarray) -> None:
        """background: float32 (3,)."""

    @abc.abstractmethod
    def _draw_particles(self, pos: np.ndarray, col: np.ndarray, rad: np.ndarray, blend: str,
                        alpha: np.ndarray) -> None:
        """pos (N, 3) f32/f64; col (1|N, 3), rad (1|N,), alpha (1|N,) f32 (length 1 = shared)."""

    def _draw_streaks(self, a: np.ndarray, b: np.ndarray, col: np.ndarray, rad: np.ndarray, blend: str,
                      alpha: np.ndarray) -> None:
        """a, b (N, 3) f32/f64; col (1|N, 3), rad (1|N,), alpha (1|N,) f32; blend "additive" | "alpha"."""
        raise NotImplementedError(f"the {self.name} renderer cannot draw streaks")

    @abc.abstractmethod
    def _draw_lines(self, a: np.ndarray, b: np.ndarray, col: np.ndarray, width_px: int) -> None:
        """a, b (M, 3) f32/f64; col (1|M, 3) f32."""

    @abc.abstractmethod
    def _draw_mesh(self, vertices: np.ndarray, triangles: np.ndarray, col: np.ndarray,
                   back: np.ndarray | None) -> None:
        """vertices (V, 3) f32/f64; triangles (T, 3) i32; col (1|V, 3) f32 (front);
        back (1|T, 3) f32, or None for the front's colours on the back too."""

    @abc.abstractmethod
    def _draw_ground(self, ground: Ground) -> None:
        ...

    @abc.abstractmethod
    def _end(self) -> np.ndarray:
        """Returns (height, width, 3) uint8."""
