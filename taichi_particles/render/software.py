"""Software renderer: Taichi kernels only, runs on every Taichi arch, no display or GPU needed.

What it draws (algorithms in ``_soft_common``, ``_soft_raster``, ``_soft_shade``):

- opaque particles: lit sphere impostors (Lambert + ambient) with per-pixel
  sphere depth, so spheres intersect each other and meshes correctly;
  perspective-correct radius in pixels, never smaller than one pixel;
- additive particles: soft discs adding colour × alpha, depth-tested, no depth write;
- alpha particles: soft discs, order-independent *weighted average*
  compositing (exact total transmittance, mean colour of the layers; it does
  not reproduce the front-to-back order of overlapping smoke puffs);
- lines (unlit, width in pixels); two-sided lit triangle meshes: depth from
  1/z interpolation, per pixel the barycentric weights of the visible triangle
  interpolate the area-weighted vertex normals (Phong shading) and the front
  colours; the back side (face normal away from the camera) shows its own
  colour, lit with the flipped normal; an infinite ground plane (checker or flat).

On archs with 64-bit atomics (CPU, CUDA, AMDGPU) opaque primitives are
rasterised as soon as they are drawn; elsewhere they are queued and
rasterised twice at ``end_frame`` (depth pass, then id pass).  Transparent
particles are always drawn at ``end_frame``, after all opaque geometry.
Image buffers are allocated once per renderer; per-frame primitive buffers
(``ti.ndarray``) grow by doubling and are kernel arguments, so neither growth
nor a new frame recompiles anything.

Limitations: no anti-aliasing; triangles crossing the near plane are skipped.
"""
from __future__ import annotations

import numpy as np
import taichi as ti

from . import _soft_common as C
from . import _soft_raster as R
from . import _soft_shade as S
from .base import Ground, Renderer, light_world
from .camera import Camera

_BLEND_MODE = {"additive": 0, "alpha": 1}


class _Buffers:
    """Named ti.ndarrays of a common length that grow by doubling (contents live for one frame).

    Each spec is a Taichi dtype (one element per item) or ``(dtype, k)`` for k scalars per item.
    """

    def __init__(self, **specs):
        self._specs = specs
        self.capacity = 0
        self.count = 0
        self.arrays: dict[str, ti.Ndarray] = {}
        self.reserve(1)
        self.count = 0

    def reserve(self, n: int) -> int:
        """Make room for n more items; returns the offset where they go."""
        need = self.count + n
        if need > C.MAX_ITEMS:
            raise ValueError(f"too many primitives in one frame ({need} > {C.MAX_ITEMS})")
        if need > self.capacity:
            cap = max(1024, 1 << (need - 1).bit_length())
            old = self.arrays
            self.arrays = {k: (ti.ndarray(s[0], shape=(cap, s[1])) if isinstance(s, tuple) else
                               ti.ndarray(s, shape=cap)) for k, s in self._specs.items()}
            if self.count:  # rare: outgrown in the middle of a frame, keep what is queued
                for k, a in old.items():
                    data = self.arrays[k].to_numpy()
                    data[:self.count] = a.to_numpy()[:self.count]
                    self.arrays[k].from_numpy(data)
            self.capacity = cap
        offset = self.count
        self.count = need
        return offset

    def __getattr__(self, name):
        try:
            return self.__dict__["arrays"][name]
        except KeyError:
            raise AttributeError(name) from None


def _has_int64_atomics() -> bool:
    arch = ti.lang.impl.current_cfg().arch
    return arch in (ti.x64, ti.arm64, ti.cuda, ti.amdgpu)


class SoftwareRenderer(Renderer):
    """Renderer written as Taichi kernels (see module docstring).

    Args:
        width, height: image size [px].
        visibility: "auto", "packed" (one pass, 64-bit atomics) or "two_pass"
            (32-bit atomics, deferred); "auto" picks "packed" where the arch has
            64-bit atomics.
    """

    name = "software"

    def __init__(self, width: int, height: int, visibility: str = "auto"):
        super().__init__(width, height)
        from .. import runtime

        if not runtime.is_initialised():
            raise RuntimeError("call taichi_particles.init() (ti.init) before creating a renderer")
        if visibility not in ("auto", "packed", "two_pass"):
            raise ValueError(f"visibility must be 'auto', 'packed' or 'two_pass', got {visibility!r}")
        if visibility == "auto":
            visibility = "packed" if _has_int64_atomics() else "two_pass"
        self.visibility = visibility
        h, w = self.height, self.width
        if visibility == "packed":
            self._vmode = C.PACKED
            self._vis = ti.field(ti.i64, shape=(h, w))
            self._zbuf = self._vis  # unused
        else:
            self._vmode = C.ID
            self._vis = ti.field(ti.i32, shape=(h, w))
            self._zbuf = ti.field(ti.f32, shape=(h, w))
            # queued opaque primitives, rasterised twice at end_frame
            self._q_points = _Buffers(pos=(ti.f32, 3), col=(ti.f32, 3), rad=ti.f32)
            self._q_lines = _Buffers(a=(ti.f32, 3), b=(ti.f32, 3), col=(ti.f32, 3), width=ti.f32)
        C.clear_vis(self._vmode, self._vis, self._zbuf)
        self._trans_fields = None  # (acc, add, logt), allocated on the first transparent draw
        self._dirty = False
        self._opaque = _Buffers(scr=C.vec4, col=C.vec3)
        self._trans = _Buffers(pos=C.vec3, col=C.vec4, rad=ti.f32, mode=ti.i32)
        self._verts = _Buffers(pos=C.vec3, nrm=C.vec3, col=C.vec3)
        self._tris = _Buffers(idx=ti.math.ivec3, back=C.vec3)
        self._lines = _Buffers(col=C.vec3)
        self._ground: Ground | None = None
        self._bg = np.zeros(3, np.float32)
        self._cam = None
        self._light = None

    @property
    def _deferred(self) -> bool:
        return self._vmode != C.PACKED

    def _vargs(self, vmode=None):
        return (self._vmode if vmode is None else vmode), self._vis, self._zbuf

    # --- frame -----------------------------------------------------------
    def _begin(self, camera: Camera, background: np.ndarray) -> None:
        if self._dirty:  # the previous frame was abandoned before end_frame
            C.clear_vis(self._vmode, self._vis, self._zbuf)
            if self._trans_fields:
                S.clear_trans(*self._trans_fields)
        self._dirty = True
        queues = (self._q_points, self._q_lines) if self._deferred else ()
        for b in (self._opaque, self._trans, self._verts, self._tris, self._lines, *queues):
            b.count = 0
        self._ground = None
        self._bg = background
        self._cam = ti.Matrix(camera.kernel_params(self.width, self.height).tolist())
        self._light = ti.Vector(light_world(camera).astype(np.float32).tolist())

    def _draw_particles(self, pos, col, rad, blend, alpha) -> None:
        n = len(pos)
        cs, rs, as_ = int(len(col) > 1), int(len(rad) > 1), int(len(alpha) > 1)
        if blend != "opaque":
            off = self._trans.reserve(n)
            t = self._trans
            R.append_transparent(n, off, _BLEND_MODE[blend], pos, col, cs, rad, rs, alpha, as_,
                                 t.pos, t.col, t.rad, t.mode)
        elif self._deferred:
            q = self._q_points
            off = q.reserve(n)
            self._opaque.reserve(n)
            R.append_rows(n, off, pos, 1, q.pos)
            R.append_rows(n, off, col, cs, q.col)
            R.append_values(n, off, rad, rs, q.rad)
        else:
            off = self._opaque.reserve(n)
            R.splat_opaque(*self._vargs(), self._cam, n, off, pos, col, cs, rad, rs,
                           self._opaque.scr, self._opaque.col)

    def _draw_lines(self, a, b, col, width_px) -> None:
        n = len(a)
        off = self._lines.reserve(n)
        if self._deferred:
            q = self._q_lines
            q.reserve(n)
            R.append_rows(n, off, a, 1, q.a)
            R.append_rows(n, off, b, 1, q.b)
            R.append_rows(n, off, col, int(len(col) > 1), q.col)
            R.append_values(n, off, np.full(1, width_px, np.float32), 0, q.width)
        else:
            R.raster_lines(*self._vargs(), self._cam, n, off, a, b, col, int(len(col) > 1),
                           np.full(1, width_px, np.float32), 0, self._lines.col)

    def _draw_mesh(self, vertices, triangles, col, back) -> None:
        nv, nt = len(vertices), len(triangles)
        voff = self._verts.reserve(nv)
        toff = self._tris.reserve(nt)
        v, t = self._verts, self._tris
        has_back = back is not None
        back, back_stride = (back, int(len(back) > 1)) if has_back else (col, 0)  # placeholder, not read
        R.append_mesh(nv, voff, nt, toff, vertices, col, int(len(col) > 1), triangles,
                      back, back_stride, int(has_back), v.pos, v.nrm, v.col, t.idx, t.back)
        if not self._deferred:
            R.raster_triangles(*self._vargs(), self._cam, nt, toff, v.pos, self._tris.idx)

    def _draw_ground(self, ground: Ground) -> None:
        self._ground = ground

    def _raster_queued(self) -> None:
        q, ql = self._q_points, self._q_lines
        for vmode in (C.DEPTH, C.ID):
            va = self._vargs(vmode)
            if q.count:
                R.splat_opaque(*va, self._cam, q.count, 0, q.pos, q.col, 1, q.rad, 1,
                               self._opaque.scr, self._opaque.col)
            if self._tris.count:
                R.raster_triangles(*va, self._cam, self._tris.count, 0, self._verts.pos, self._tris.idx)
            if ql.count:
                R.raster_lines(*va, self._cam, ql.count, 0, ql.a, ql.b, ql.col, 1, ql.width, 1, self._lines.col)

    def _end(self) -> np.ndarray:
        if self._deferred:
            self._raster_queued()
        g = self._ground or Ground()
        t = self._trans
        if t.count:
            if self._trans_fields is None:
                h, w = self.height, self.width
                self._trans_fields = (ti.Vector.field(4, ti.f32, shape=(h, w)),
                                      ti.Vector.field(3, ti.f32, shape=(h, w)), ti.field(ti.f32, shape=(h, w)))
                S.clear_trans(*self._trans_fields)
            S.splat_transparent(*self._vargs(), self._cam, t.count, int(self._ground is not None), g.height,
                                t.pos, t.col, t.rad, t.mode, *self._trans_fields)
        trans = self._trans_fields if t.count else (self._vis,) * 3  # placeholders, not compiled in
        out = np.empty((self.height, self.width, 3), np.uint8)
        v = self._verts
        S.compose(*self._vargs(), self._cam, ti.Vector(self._bg.tolist()), self._light, out,
                  self._opaque.scr, self._opaque.col, v.pos, v.nrm, v.col, self._tris.idx, self._tris.back,
                  self._lines.col,
                  self._ground is not None, g.height, ti.Vector(list(g.color)), int(g.checker), g.tile,
                  t.count > 0, *trans)
        self._dirty = False
        return out
