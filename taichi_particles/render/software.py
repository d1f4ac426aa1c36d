"""Software renderer: Taichi kernels only, runs on every Taichi arch, no display or GPU needed.

What it draws (algorithms in ``_soft_common``, ``_soft_raster``, ``_soft_shade``, ``_trans_layer``):

- opaque particles: lit sphere impostors (Lambert + ambient) with per-pixel
  sphere depth, so spheres intersect each other and meshes correctly;
  perspective-correct radius in pixels, never smaller than one pixel;
- additive particles: soft discs adding colour × alpha, depth-tested, no depth write;
- alpha particles: soft discs, order-independent *weighted average*
  compositing (exact total transmittance, mean colour of the layers; it does
  not reproduce the front-to-back order of overlapping smoke puffs);
- streaks (sparks): soft capsules from start to end, additive or alpha like the discs;
- lines (unlit, width in pixels); two-sided lit triangle meshes: depth from
  1/z interpolation, per pixel the barycentric weights of the visible triangle
  interpolate the area-weighted vertex normals (Phong shading) and the front
  colours; the back side (face normal away from the camera) shows its own
  colour, lit with the flipped normal; an infinite ground plane (checker or flat);
- soft shadows of the opaque balls and the meshes on the ground, from the key
  light (``shadows``; algorithm in ``_soft_shadow``);
- supersampling (``aa`` = 1 .. 4): every buffer is (aa·H, aa·W), the camera sees
  the same view at aa× the focal length in pixels, lines are aa× wider, and the
  compose pass averages each output pixel's aa × aa samples (a box filter);
  pixels whose samples all see the same ball, triangle, floor tile or sky are
  shaded with less work (``adaptive``, the default; see ``_soft_shade``).

On the CPU the opaque balls of a draw call (up to ``_soft_bands.MAX_BANDED``) are splatted by
bands of sample rows, one thread per band, without atomics (``bands``; see ``_soft_bands``).
On archs with 64-bit atomics (CPU, CUDA, AMDGPU) opaque primitives are
rasterised as soon as they are drawn; elsewhere they are queued and
rasterised twice at ``end_frame`` (depth pass, then id pass).  Transparent
particles and streaks are always drawn at ``end_frame``, after all opaque geometry.
Image buffers are allocated once per renderer; per-frame primitive buffers
(``ti.ndarray``) grow by doubling and are kernel arguments, so neither growth
nor a new frame recompiles anything.

Limitations: triangles crossing the near plane are skipped; shadows fall on the
ground only (not on balls or meshes) and from one ground plane (the last drawn).
"""
from __future__ import annotations

import numpy as np
import taichi as ti

from .. import runtime
from .base import Ground, Renderer, light_world
from .camera import Camera
from .kernels import bands as SB
from .kernels import common as C
from .kernels import raster as R
from .kernels import shade as S
from .kernels import shadow as SH
from .kernels.common import Buffers as _Buffers
from .kernels.transparent import TransparentLayer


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
        shadows: draw the opaque balls' and meshes' soft shadows on the ground (the balls'
            position and radius arrays are read again at ``end_frame``: keep them unchanged
            until then).
        aa: supersampling factor 1 .. 4 (aa × aa samples per pixel; cost ≈ aa² per pixel).
        adaptive: with aa > 1, shade a pixel whose samples all see the same triangle, floor
            tile or sky once at its centre, and skip the floor where one ball covers it
            (False: shade every sample, the reference the adaptive pass is tested against).
        bands: on the CPU with "packed" visibility, splat up to ``_soft_bands.MAX_BANDED`` balls
            per draw call by bands of sample rows, one thread per band, without atomics; the
            same picture (False: the atomic splat, the reference it is tested against).
    """

    name = "software"

    def __init__(self, width: int, height: int, visibility: str = "auto", shadows: bool = False, aa: int = 1,
                 adaptive: bool = True, bands: bool = True):
        super().__init__(width, height)
        if aa not in (1, 2, 3, 4):
            raise ValueError(f"aa must be 1, 2, 3 or 4, got {aa!r}")
        self.aa, self.shadows, self.adaptive = int(aa), bool(shadows), bool(adaptive)
        self.splat_path = ""  # how the last opaque balls were splatted: "bands" or "atomic"
        if not runtime.is_initialised():
            raise RuntimeError("call taichi_particles.init() (ti.init) before creating a renderer")
        if visibility not in ("auto", "packed", "two_pass"):
            raise ValueError(f"visibility must be 'auto', 'packed' or 'two_pass', got {visibility!r}")
        if visibility == "auto":
            visibility = "packed" if _has_int64_atomics() else "two_pass"
        self.visibility = visibility
        h, w = self.height * self.aa, self.width * self.aa  # the sample grid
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
        cpu = ti.lang.impl.current_cfg().arch in (ti.x64, ti.arm64)
        self._bands = SB.Bands(h) if bands and cpu and visibility == "packed" else None
        self._layer = TransparentLayer(h, w)  # transparent discs and streaks
        self._dirty = False
        self._opaque = _Buffers(scr=C.vec4, col=C.vec3)
        self._verts = _Buffers(pos=C.vec3, nrm=C.vec3, col=C.vec3)
        self._tris = _Buffers(idx=ti.math.ivec3, back=C.vec3)
        self._lines = _Buffers(col=C.vec3)
        self._shadow = SH.ShadowMap(bands=bands and cpu) if self.shadows else None
        self._mesh_pts: list = []  # this frame's mesh vertices (numpy), to fit the shadow map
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
        self._layer.begin()
        self._dirty = True
        queues = (self._q_points, self._q_lines) if self._deferred else ()
        for b in (self._opaque, self._verts, self._tris, self._lines, *queues):
            b.count = 0
        self._ground = None
        if self._shadow is not None:
            self._shadow.begin()
        self._mesh_pts = []
        self._bg = background
        self._cam = ti.Matrix(camera.kernel_params(self.width * self.aa, self.height * self.aa).tolist())
        self._light_np = light_world(camera).astype(np.float32)
        self._light = ti.Vector(self._light_np.tolist())

    def _draw_particles(self, pos, col, rad, blend, alpha) -> None:
        n = len(pos)
        cs, rs = int(len(col) > 1), int(len(rad) > 1)
        if blend != "opaque":
            self._layer.add_discs(pos, col, rad, blend, alpha)
            return
        if self._shadow is not None:
            self._shadow.add_balls(pos, rad)
        if self._deferred:
            q = self._q_points
            off = q.reserve(n)
            self._opaque.reserve(n)
            R.append_rows(n, off, pos, 1, q.pos)
            R.append_rows(n, off, col, cs, q.col)
            R.append_values(n, off, rad, rs, q.rad)
        else:
            off = self._opaque.reserve(n)
            o = self._opaque
            if self._bands is not None and n <= SB.MAX_BANDED:
                self.splat_path = "bands"
                bands = self._bands
                R.project_balls(self._cam, n, off, pos, col, cs, rad, rs, o.scr, o.col, bands.rows, bands.spans(n))
                bands.list(n)
                with runtime.task_per_iteration():
                    R.splat_bands(self._vis, self._cam, off, rad, rs, o.scr, bands.start, bands.items)
            else:
                self.splat_path = "atomic"
                R.splat_opaque(*self._vargs(), self._cam, n, off, pos, col, cs, rad, rs, o.scr, o.col)

    def _draw_streaks(self, a, b, col, rad, blend, alpha) -> None:
        self._layer.add_streaks(a, b, col, rad, blend, alpha)

    def _draw_lines(self, a, b, col, width_px) -> None:
        n = len(a)
        width_px *= self.aa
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
        if self._shadow is not None:
            self._mesh_pts.append(vertices)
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

    def _splat_shadows(self, g: Ground):
        """Shadow map of this frame's opaque balls and meshes on the ground g: (on, map
        parameters, nx, nz); off when none can fall on it (no ground, light near the
        horizon, eye below the ground, nothing drawn)."""
        off = (False, ti.Vector([0.0, 0.0, 1.0, 0.0]), 0, 0)
        if not (self._shadow is not None and self._ground is not None and self._light_np[1] >= SH.MIN_LIGHT_Y
                and self.camera.position[1] > g.height):
            return off
        smap, nx, nz = self._shadow.splat(self._light_np, g.height, self._verts.pos, self._tris.idx,
                                          self._tris.count, self._mesh_pts)
        return (nx > 0, ti.Vector(list(smap)), nx, nz) if nx else off

    def _end(self) -> np.ndarray:
        if self._deferred:
            self._raster_queued()
        g = self._ground or Ground()
        shadowed = self._splat_shadows(g)
        layered = self._layer.count > 0
        if layered:
            trans = self._layer.splat(*self._vargs(), self._cam, int(self._ground is not None), g.height)
        else:
            trans = (self._vis,) * 3  # placeholders, not compiled in
        out = np.empty((self.height, self.width, 3), np.uint8)
        v = self._verts
        S.compose(*self._vargs(), self._cam, ti.Vector(self._bg.tolist()), self._light, out,
                  self._opaque.scr, self._opaque.col, v.pos, v.nrm, v.col, self._tris.idx, self._tris.back,
                  self._lines.col,
                  self._ground is not None, g.height, ti.Vector(list(g.color)), int(g.checker), g.tile,
                  layered, *trans, shadowed[0], self._shadow.tau if shadowed[0] else self._vis, *shadowed[1:],
                  self.aa, self.adaptive)
        self._layer.composed()
        self._dirty = False
        return out
