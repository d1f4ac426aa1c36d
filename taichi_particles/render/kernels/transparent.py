"""The transparent layer, drawn the same way by both renderers: soft discs (particles) and
soft streaks (sparks), additive or alpha, after all opaque geometry, depth-tested against
it and writing no depth.

- A disc: the particle's radius r [m] projected at its depth z [m], ρ = max(r f / z,
  MIN_SPLAT_PX) [px] (f: focal length [px]); at a pixel d px from the projected centre
  the weight is w = α (1 − d²/ρ²).
- A streak from a to b [m]: a capsule about the projected segment; at a pixel d px from
  it, nearest at segment parameter t ∈ [0, 1], ρ(t) = ρ_a + t (ρ_b − ρ_a) and
  w = α (1 − d²/ρ(t)²); its depth z(t) interpolates 1/z (affine in screen space).  A
  streak of length 0 is a disc.
- A pixel is covered when the front of the sphere (capsule) there, z − r √(1 − d²/ρ²),
  is nearer than the opaque depth z_o (and the ground).
- additive: add += rgb w.  alpha: weighted-average order-independent transparency
  (Bavoil & Myers 2008): acc += (rgb w, w), log T += log(1 − w) (w ≤ 0.999).  The
  compose pass then gives c = c_opaque T + (acc.rgb / acc.w) (1 − T) + add, so
  overlapping additive particles add up, and alpha ones never exceed their colour over
  black.
"""

import taichi as ti

from .common import (
    EMPTY32,
    MIN_SPLAT_PX,
    Buffers,
    cam_t,
    centre_span,
    ground_depth,
    nd_any1,
    nd_any2,
    nd_f32,
    nd_i32,
    nd_vec3,
    nd_vec4,
    over_layer,
    pixel_ray,
    pixel_span,
    rgb_row,
    to_screen,
    to_view,
    vec3,
    vec4,
    vis_read,
    xyz_row,
)

BLEND_MODE = {"additive": 0, "alpha": 1}
MAX_ALPHA = 0.999
"""largest layer weight of alpha compositing (log(1 − w) stays finite)"""


@ti.kernel
def append_discs(n: ti.i32, offset: ti.i32, mode: ti.i32, pos: nd_any2, col: nd_any2, col_stride: ti.i32,
                 rad: nd_any1, rad_stride: ti.i32, alpha: nd_any1, alpha_stride: ti.i32,
                 tpos: nd_vec3, tcol: nd_vec4, trad: nd_f32, tmode: nd_i32):
    """Queue transparent particles (mode 0 additive, 1 alpha); splatted after all opaque geometry."""
    for i in range(n):
        j = offset + i
        c = rgb_row(col, i, col_stride)
        tpos[j] = xyz_row(pos, i)
        tcol[j] = ti.Vector([c[0], c[1], c[2], ti.cast(alpha[i * alpha_stride], ti.f32)])
        trad[j] = ti.cast(rad[i * rad_stride], ti.f32)
        tmode[j] = mode


@ti.kernel
def append_streaks(n: ti.i32, offset: ti.i32, mode: ti.i32, a: nd_any2, b: nd_any2, col: nd_any2,
                   col_stride: ti.i32, rad: nd_any1, rad_stride: ti.i32, alpha: nd_any1, alpha_stride: ti.i32,
                   ta: nd_vec3, tb: nd_vec3, tcol: nd_vec4, trad: nd_f32, tmode: nd_i32):
    """Queue streaks from a [m] to b [m] (mode 0 additive, 1 alpha)."""
    for i in range(n):
        j = offset + i
        c = rgb_row(col, i, col_stride)
        ta[j] = xyz_row(a, i)
        tb[j] = xyz_row(b, i)
        tcol[j] = ti.Vector([c[0], c[1], c[2], ti.cast(alpha[i * alpha_stride], ti.f32)])
        trad[j] = ti.cast(rad[i * rad_stride], ti.f32)
        tmode[j] = mode


@ti.kernel
def clear_trans(acc: ti.template(), add: ti.template(), logt: ti.template()):
    for y, x in acc:
        acc[y, x] = vec4(0.0)
        add[y, x] = vec3(0.0)
        logt[y, x] = 0.0


@ti.func
def _opaque_depth(vmode: ti.template(), vis: ti.template(), zbuf: ti.template(), cam, ground_on, ground_h, y, x):
    _, zo, _, _ = vis_read(vmode, vis, zbuf, y, x)
    if ground_on:
        zo = ti.min(zo, ground_depth(cam, pixel_ray(cam, x, y), ground_h))
    return zo


@ti.func
def _deposit(mode, c, w, y, x, acc: ti.template(), add: ti.template(), logt: ti.template()):
    """Add a layer of colour c.xyz at weight w to pixel (y, x): additive (mode 0) or alpha (mode 1)."""
    if mode == 0:
        add[y, x] += c.xyz * w
    else:
        wa = ti.min(w, MAX_ALPHA)
        acc[y, x] += vec4(c.xyz * wa, wa)
        logt[y, x] += ti.log(1.0 - wa)


@ti.kernel
def splat_discs(vmode: ti.template(), vis: ti.template(), zbuf: ti.template(), cam: cam_t, n: ti.i32,
                ground_on: ti.i32, ground_h: ti.f32, tpos: nd_vec3, tcol: nd_vec4, trad: nd_f32,
                tmode: nd_i32, acc: ti.template(), add: ti.template(), logt: ti.template()):
    """Soft discs, w = α (1 − d²/ρ²) (module docstring)."""
    w, h = acc.shape[1], acc.shape[0]
    for i in range(n):
        v = to_view(cam, tpos[i])
        r = trad[i]
        if v[2] > cam[3, 3] and r > 0.0:
            s = to_screen(cam, v)
            rc = ti.max(r / v[2] * cam[0, 3], MIN_SPLAT_PX)
            c = tcol[i]
            inv = 1.0 / (rc * rc)
            y0, y1 = centre_span(s[1], rc, h)
            for y in range(y0, y1 + 1):
                dy = y + 0.5 - s[1]
                x0, x1 = centre_span(s[0], ti.sqrt(ti.max(rc * rc - dy * dy, 0.0)), w)
                for x in range(x0, x1 + 1):
                    dx = x + 0.5 - s[0]
                    d2 = ti.min((dx * dx + dy * dy) * inv, 1.0)
                    if v[2] - r * ti.sqrt(1.0 - d2) < _opaque_depth(vmode, vis, zbuf, cam, ground_on, ground_h, y, x):
                        _deposit(tmode[i], c, c[3] * (1.0 - d2), y, x, acc, add, logt)


@ti.kernel
def splat_streaks(vmode: ti.template(), vis: ti.template(), zbuf: ti.template(), cam: cam_t, n: ti.i32,
                  ground_on: ti.i32, ground_h: ti.f32, ta: nd_vec3, tb: nd_vec3, tcol: nd_vec4, trad: nd_f32,
                  tmode: nd_i32, acc: ti.template(), add: ti.template(), logt: ti.template()):
    """Soft capsules about the projected segments a → b, w = α (1 − d²/ρ(t)²) (module
    docstring); segments are clipped to the near plane, boxes to the screen."""
    w, h = acc.shape[1], acc.shape[0]
    near, f = cam[3, 3], cam[0, 3]
    for i in range(n):
        a = to_view(cam, ta[i])
        b = to_view(cam, tb[i])
        r = trad[i]
        if (a[2] > near or b[2] > near) and r > 0.0:
            if a[2] <= near:
                a = b + (a - b) * ((b[2] - near * 1.0001) / (b[2] - a[2]))
            if b[2] <= near:
                b = a + (b - a) * ((a[2] - near * 1.0001) / (a[2] - b[2]))
            sa, sb = to_screen(cam, a), to_screen(cam, b)
            ra = ti.max(r / sa[2] * f, MIN_SPLAT_PX)
            rb = ti.max(r / sb[2] * f, MIN_SPLAT_PX)
            rm = ti.max(ra, rb)
            d = sb - sa
            len2 = d[0] * d[0] + d[1] * d[1]
            inv_len2 = 1.0 / len2 if len2 > 1e-12 else 0.0
            c = tcol[i]
            x0, x1 = pixel_span(ti.min(sa[0], sb[0]) - rm, ti.max(sa[0], sb[0]) + rm, w)
            y0, y1 = pixel_span(ti.min(sa[1], sb[1]) - rm, ti.max(sa[1], sb[1]) + rm, h)
            for y in range(y0, y1 + 1):
                py = y + 0.5
                for x in range(x0, x1 + 1):
                    px = x + 0.5
                    t = ti.math.clamp(((px - sa[0]) * d[0] + (py - sa[1]) * d[1]) * inv_len2, 0.0, 1.0)
                    ex, ey = px - (sa[0] + t * d[0]), py - (sa[1] + t * d[1])
                    rho = ra + t * (rb - ra)
                    q = (ex * ex + ey * ey) / (rho * rho)
                    if q < 1.0:
                        z = 1.0 / (1.0 / sa[2] + t * (1.0 / sb[2] - 1.0 / sa[2]))
                        if z - r * ti.sqrt(1.0 - q) < _opaque_depth(vmode, vis, zbuf, cam, ground_on, ground_h, y, x):
                            _deposit(tmode[i], c, c[3] * (1.0 - q), y, x, acc, add, logt)


@ti.kernel
def depth_from_ggui(depth: ti.template(), near: ti.f32, far: ti.f32, vis: ti.template(), zbuf: ti.template()):
    """GGUI's depth buffer, (W, H) with row 0 at the bottom, reversed Z:
    d = n (f − z) / (z (f − n)), so z = n f / (n + d (f − n)); d = 0 where nothing was drawn.
    Fills the (H, W) ``zbuf`` [m] and ``vis`` (0: covered, EMPTY32: empty) of the DEPTH/ID layout."""
    h = zbuf.shape[0]
    for y, x in zbuf:
        dv = depth[x, h - 1 - y]
        if dv > 0.0:
            vis[y, x] = 0
            zbuf[y, x] = near * far / (near + dv * (far - near))
        else:
            vis[y, x] = EMPTY32
            zbuf[y, x] = ti.math.inf


@ti.kernel
def compose_over(image: ti.types.ndarray(dtype=ti.f32, ndim=3), out: ti.types.ndarray(dtype=ti.u8, ndim=3),
                 acc: ti.template(), add: ti.template(), logt: ti.template()):
    """GGUI's picture (W, H, 4) in [0, 1], row 0 at the bottom, under the transparent layer:
    c = c_opaque T + (acc.rgb / acc.w) (1 − T) + add → ``out`` (H, W, 3) uint8; clears the layer."""
    h = out.shape[0]
    for y, x in acc:
        c = ti.math.clamp(vec3(image[x, h - 1 - y, 0], image[x, h - 1 - y, 1], image[x, h - 1 - y, 2]), 0.0, 1.0)
        c = over_layer(c, acc, add, logt, y, x)
        for k in ti.static(range(3)):
            out[y, x, k] = ti.cast(ti.math.clamp(c[k], 0.0, 1.0) * 255.0 + 0.5, ti.u8)


class TransparentLayer:
    """One frame's transparent discs and streaks and the (H, W) buffers they accumulate
    into (allocated on first use).  ``fields`` = (acc vec4, add vec3, log T f32)."""

    def __init__(self, height: int, width: int):
        self.shape = (int(height), int(width))
        self.discs = Buffers(pos=vec3, col=vec4, rad=ti.f32, mode=ti.i32)
        self.streaks = Buffers(a=vec3, b=vec3, col=vec4, rad=ti.f32, mode=ti.i32)
        self.fields = None
        self._dirty = False

    @property
    def count(self) -> int:
        return self.discs.count + self.streaks.count

    def begin(self) -> None:
        """Forget the last frame's items (and clear its buffers if it was abandoned unsplatted)."""
        if self._dirty and self.fields is not None:
            clear_trans(*self.fields)
        self._dirty = False
        self.discs.count = self.streaks.count = 0

    def add_discs(self, pos, col, rad, blend: str, alpha) -> None:
        """pos (N, 3); col (1|N, 3), rad (1|N,), alpha (1|N,) (length 1 = shared)."""
        n = len(pos)
        off = self.discs.reserve(n)
        d = self.discs
        append_discs(n, off, BLEND_MODE[blend], pos, col, int(len(col) > 1), rad, int(len(rad) > 1), alpha,
                     int(len(alpha) > 1), d.pos, d.col, d.rad, d.mode)

    def add_streaks(self, a, b, col, rad, blend: str, alpha) -> None:
        """a, b (N, 3); col (1|N, 3), rad (1|N,), alpha (1|N,)."""
        n = len(a)
        off = self.streaks.reserve(n)
        s = self.streaks
        append_streaks(n, off, BLEND_MODE[blend], a, b, col, int(len(col) > 1), rad, int(len(rad) > 1), alpha,
                       int(len(alpha) > 1), s.a, s.b, s.col, s.rad, s.mode)

    def splat(self, vmode, vis, zbuf, cam, ground_on: int, ground_h: float):
        """Accumulate every queued item against the opaque depth (vis/zbuf in ``vmode``
        layout, plus the ground y = ground_h [m] when ground_on); returns ``fields``."""
        if self.fields is None:
            h, w = self.shape
            self.fields = (ti.Vector.field(4, ti.f32, shape=(h, w)), ti.Vector.field(3, ti.f32, shape=(h, w)),
                           ti.field(ti.f32, shape=(h, w)))
            clear_trans(*self.fields)
        self._dirty = True  # the compose pass clears them
        d, s = self.discs, self.streaks
        if d.count:
            splat_discs(vmode, vis, zbuf, cam, d.count, ground_on, ground_h, d.pos, d.col, d.rad, d.mode,
                        *self.fields)
        if s.count:
            splat_streaks(vmode, vis, zbuf, cam, s.count, ground_on, ground_h, s.a, s.b, s.col, s.rad, s.mode,
                          *self.fields)
        return self.fields

    def composed(self) -> None:
        """The compose pass has read and cleared ``fields``."""
        self._dirty = False
