"""Software renderer: Taichi kernels only, runs on every Taichi arch, no display or GPU needed.

What it draws (see ``_soft_kernels`` for the algorithms):

- opaque particles: lit sphere impostors (Lambert + ambient) with per-pixel
  sphere depth, so spheres intersect each other and meshes correctly;
  perspective-correct radius in pixels, never smaller than one pixel;
- additive particles: soft discs adding colour × alpha, depth-tested, no depth write;
- alpha particles: soft discs, order-independent *weighted average*
  compositing (exact total transmittance, mean colour of the layers; it does
  not reproduce the front-to-back order of overlapping smoke puffs);
- lines (unlit, width in pixels), two-sided lit triangle meshes with smooth
  vertex normals, an infinite ground plane (checker or flat).

Opaque primitives are rasterised as soon as they are drawn; transparent
particles are queued and drawn at ``end_frame`` (after all opaque geometry).
Image buffers are allocated once per renderer; per-frame primitive buffers
(``ti.ndarray``) grow by doubling, and kernels take them as arguments, so
growing never recompiles and nothing recompiles from frame to frame.

Limitations: no anti-aliasing; triangles crossing the near plane are skipped.
"""
from __future__ import annotations

import numpy as np
import taichi as ti

from . import _soft_kernels as K
from .base import Ground, Renderer, light_world
from .camera import Camera

_BLEND_MODE = {"additive": 0, "alpha": 1}


class _Buffers:
    """Named ti.ndarrays of a common length that grow by doubling (contents are per frame)."""

    def __init__(self, **dtypes):
        self._dtypes = dtypes
        self.capacity = 0
        self.count = 0
        self.arrays: dict[str, ti.Ndarray] = {}
        self.reserve(1)

    def reserve(self, n: int) -> int:
        """Make room for n more items; returns the offset where they go."""
        need = self.count + n
        if need > K.MAX_ITEMS:
            raise ValueError(f"too many primitives in one frame ({need} > {K.MAX_ITEMS})")
        if need > self.capacity:
            cap = max(1024, 1 << (need - 1).bit_length())
            old = self.arrays
            self.arrays = {k: ti.ndarray(dt, shape=cap) for k, dt in self._dtypes.items()}
            if self.count:  # keep what this frame already queued
                for k, a in old.items():
                    _copy_prefix(self.arrays[k], a, self.count)
            self.capacity = cap
        offset = self.count
        self.count = need
        return offset

    def __getattr__(self, name):
        try:
            return self.__dict__["arrays"][name]
        except KeyError:
            raise AttributeError(name) from None


def _copy_prefix(dst: ti.Ndarray, src: ti.Ndarray, n: int) -> None:
    # rare (a buffer outgrowing its capacity mid-frame): round-trip through numpy
    data = dst.to_numpy()
    data[:n] = src.to_numpy()[:n]
    dst.from_numpy(data)


class SoftwareRenderer(Renderer):
    """Renderer written as Taichi kernels (see module docstring).

    Args:
        width, height: image size [px].
    """

    name = "software"

    def __init__(self, width: int, height: int):
        super().__init__(width, height)
        from .. import runtime

        if not runtime.is_initialised():
            raise RuntimeError("call taichi_particles.init() (ti.init) before creating a renderer")
        h, w = self.height, self.width
        self._vis = ti.field(ti.i64, shape=(h, w))
        self._trans_fields = None  # (acc, add, logt), allocated on first transparent draw
        K.clear_vis(self._vis)
        self._dirty = False
        self._opaque = _Buffers(scr=K.vec4, col=K.vec3)
        self._trans = _Buffers(pos=K.vec3, col=K.vec4, rad=ti.f32, mode=ti.i32)
        self._verts = _Buffers(pos=K.vec3, nrm=K.vec3, col=K.vec3)
        self._tris = _Buffers(idx=ti.math.ivec3)
        self._lines = _Buffers(col=K.vec3)
        self._ground: Ground | None = None
        self._bg = np.zeros(3, np.float32)
        self._cam = None
        self._light = np.zeros(3, np.float32)

    # --- frame -----------------------------------------------------------
    def _begin(self, camera: Camera, background: np.ndarray) -> None:
        if self._dirty:  # a previous frame was abandoned before end_frame
            K.clear_vis(self._vis)
            if self._trans_fields:
                K.clear_trans(*self._trans_fields)
        self._dirty = True
        for b in (self._opaque, self._trans, self._verts, self._tris, self._lines):
            b.count = 0
        self._ground = None
        self._bg = background
        self._cam = ti.Matrix(camera.kernel_params(self.width, self.height).tolist())
        self._light = ti.Vector(light_world(camera).astype(np.float32).tolist())

    def _draw_particles(self, pos, col, rad, blend, alpha) -> None:
        n = len(pos)
        cs, rs, as_ = int(len(col) > 1), int(len(rad) > 1), int(len(alpha) > 1)
        if blend == "opaque":
            off = self._opaque.reserve(n)
            K.splat_opaque(self._vis, self._cam, n, off, pos, col, cs, rad, rs,
                           self._opaque.scr, self._opaque.col)
        else:
            off = self._trans.reserve(n)
            t = self._trans
            K.append_transparent(n, off, _BLEND_MODE[blend], pos, col, cs, rad, rs, alpha, as_,
                                 t.pos, t.col, t.rad, t.mode)

    def _draw_lines(self, a, b, col, width_px) -> None:
        n = len(a)
        off = self._lines.reserve(n)
        K.raster_lines(self._vis, self._cam, n, off, width_px, a, b, col, int(len(col) > 1), self._lines.col)

    def _draw_mesh(self, vertices, triangles, col) -> None:
        nv, nt = len(vertices), len(triangles)
        voff = self._verts.reserve(nv)
        toff = self._tris.reserve(nt)
        v = self._verts
        K.append_mesh(nv, voff, nt, toff, vertices, col, int(len(col) > 1), triangles,
                      v.pos, v.nrm, v.col, self._tris.idx)
        K.raster_triangles(self._vis, self._cam, nt, toff, v.pos, self._tris.idx)

    def _draw_ground(self, ground: Ground) -> None:
        self._ground = ground

    def _end(self) -> np.ndarray:
        g = self._ground or Ground()
        has_trans = self._trans.count > 0
        if has_trans:
            if self._trans_fields is None:
                h, w = self.height, self.width
                self._trans_fields = (ti.Vector.field(4, ti.f32, shape=(h, w)),
                                      ti.Vector.field(3, ti.f32, shape=(h, w)),
                                      ti.field(ti.f32, shape=(h, w)))
                K.clear_trans(*self._trans_fields)
            t = self._trans
            K.splat_transparent(self._vis, self._cam, t.count, int(self._ground is not None), g.height,
                                t.pos, t.col, t.rad, t.mode, *self._trans_fields)
        trans = self._trans_fields if has_trans else (self._vis, self._vis, self._vis)
        out = np.empty((self.height, self.width, 3), np.uint8)
        v = self._verts
        K.compose(self._vis, self._cam, ti.Vector(self._bg.tolist()), self._light, out,
                  self._opaque.scr, self._opaque.col, v.pos, v.nrm, v.col, self._tris.idx, self._lines.col,
                  self._ground is not None, g.height, ti.Vector(list(g.color)), int(g.checker), g.tile,
                  has_trans, *trans)
        self._dirty = False
        return out
