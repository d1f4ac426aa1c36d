"""Soft shadows on the ground plane y = h for the software renderer, from the key light.

Shadows live in a shadow map on the ground: a grid ``tau`` of nx × nz square texels
(side ``texel`` [m], corner (x0, z0) [m]) of optical depths, chosen each frame to
cover every caster's shadow; each caster adds τ = −ln(1 − o) at the texel centres
it shades; the compose pass reads τ bilinearly at each ground pixel and lights it
with (l: unit vector towards the light, n = +y)

    shade = colour · (AMBIENT + DIFFUSE · max(0, n·l) · (1 − occ)),   occ = 1 − e^(−Σ τ),

so a shadow removes the key light and keeps the ambient; overlapping shadows
combine like independent occluders, 1 − occ = Π (1 − o_i).

- A ball (centre p [m], radius r [m], height above ground d_y = p_y − h) casts the
  shadow of its cylinder along l: its axis meets the ground at q = p − l · d_y / l_y,
  and a ground point g lies ρ = sqrt(|g − q|² − ((g − q)·l)²) from that axis (an ellipse
  of semi-axes r and r / l_y on the ground).  The key light is a disc of angular radius
  θ = LIGHT_TAN, so the penumbra's half-width is σ = min(θ · d_y / l_y, SOFT_MAX · r) + SOFT_MIN · r and

      τ(ρ) = τ_0 · S((r + σ − ρ) / (r + σ − |r − σ|)),   S(t) = t²(3 − 2t) on [0, 1],
      τ_0 = −ln(1 − o_0),   o_0 = min(1, r²/σ², MAX_OCCLUSION)

  (inside |r − σ| the occlusion is o_0: full shadow, or the light disc's covered
  fraction r²/σ² for a small ball far up; it fades to nothing at r + σ.  The
  smoothstep runs in optical depth, so no logarithm is taken per texel).
  A ball whose shadow is narrower than a texel puts its core's area instead into the
  nearest texel: o = min(1, o_0 π r² / (l_y · texel²)).
- A mesh triangle is projected onto the ground along l (each vertex v goes to
  v − l · max(v_y − h, 0) / l_y) and rasterised into the map with o = MESH_OCCLUSION
  (hard-edged at the texel size; the bilinear read softens the edge).

The texel is the map's extent / MAP_TEXELS, or larger when the balls' splats would
cover more than SPLAT_BUDGET texels in all (Σ π r_out² / (l_y · texel²)): the cost of a
frame's shadows stays bounded for 1M balls, whose shadows then blur into a soft mass.
"""
import math

import numpy as np
import taichi as ti

from ...runtime import task_per_iteration
from .bands import BAND_ROWS, MAX_BANDED, Bands
from .common import nd_any1, nd_any2, nd_i32, nd_ivec2, nd_ivec3, nd_vec3, vec3, xyz_row

LIGHT_TAN = 0.04
"""tan of the key light's angular radius (≈ 2.3°): penumbra half-width per metre from ball to ground"""
SOFT_MIN = 0.15
"""penumbra half-width of a ball touching the ground, in radii (a contact shadow with a soft edge)"""
SOFT_MAX = 2.0
"""the distance-driven part of the penumbra is capped at this many radii (a splat stays ≤ (3.15 r)² / l_y)"""
MAX_OCCLUSION = 0.999
"""o is clamped here so that τ = −ln(1 − o) stays finite"""
MESH_OCCLUSION = MAX_OCCLUSION
"""occlusion o of the key light under a mesh triangle (full: two triangles over a texel look like one)"""
MIN_LIGHT_Y = 0.05
"""no shadows when the light is this close to the horizon (l_y < MIN_LIGHT_Y): they would be endless"""
MAP_TEXELS = 1024
"""texels along the map's longer side, at most"""
SPLAT_BUDGET = 0.5e6
"""texels the balls' splats may cover per frame, in all"""
CHUNKS = 64
"""parallel chunks of the bounds reduction"""


@ti.func
def _ball(light, ground_h, p, r):
    """-> (q: shadow centre on the ground, r_out: outer radius of the shadow [m], width of its
    rim [m], τ_0: optical depth of its core) of a ball at p [m] of radius r [m] (see module)."""
    dy = ti.max(p[1] - ground_h, 0.0)
    q = p - light * (dy / light[1])
    q[1] = ground_h
    sigma = ti.min(LIGHT_TAN * dy / light[1], SOFT_MAX * r) + SOFT_MIN * r
    r_out = r + sigma
    width = ti.max(r_out - ti.abs(r - sigma), 1e-6 * r)
    return q, r_out, width, -ti.log(1.0 - ti.min(r * r / (sigma * sigma), MAX_OCCLUSION))


@ti.func
def _caster(pos: ti.template(), rad: ti.template(), rad_stride, i):
    """Ball i's centre [m] and radius [m]."""
    return xyz_row(pos, i), ti.cast(rad[i * rad_stride], ti.f32)


@ti.func
def _casts(ground_h, p, r):
    """Whether a ball at p [m] of radius r [m] casts a shadow (r > 0, not wholly below the ground)."""
    return r > 0.0 and p[1] - ground_h > -r


@ti.kernel
def ball_bounds(light: vec3, ground_h: ti.f32, n: ti.i32, pos: nd_any2, rad: nd_any1, rad_stride: ti.i32,
                out: ti.types.ndarray(dtype=ti.f32, ndim=2)):
    """Per chunk c of the n balls: out[c] = (min x, min z, max x, max z) of their shadows' boxes
    [m] and the area they cover, Σ π r_out² / l_y [m²] (balls below the ground are skipped)."""
    for c in range(CHUNKS):
        lo = ti.Vector([1e30, 1e30])
        hi = ti.Vector([-1e30, -1e30])
        area = 0.0
        for i in range(c * n // CHUNKS, (c + 1) * n // CHUNKS):
            p, r = _caster(pos, rad, rad_stride, i)
            if _casts(ground_h, p, r):
                q, r_out, _, _ = _ball(light, ground_h, p, r)
                m = r_out / light[1]  # the ellipse's long semi-axis bounds both
                lo = ti.min(lo, ti.Vector([q[0] - m, q[2] - m]))
                hi = ti.max(hi, ti.Vector([q[0] + m, q[2] + m]))
                area += math.pi * r_out * m
        out[c, 0], out[c, 1], out[c, 2], out[c, 3], out[c, 4] = lo[0], lo[1], hi[0], hi[1], area


@ti.kernel
def clear_map(tau: ti.template(), nx: ti.i32, nz: ti.i32):
    for i, j in ti.ndrange(nx, nz):
        tau[i, j] = 0.0


@ti.func
def _footprint(light, ground_h, x0, z0, texel, nx, nz, p, r):
    """Where the shadow of a ball at p [m] of radius r [m] goes in the map: (kind, i0, i1, j0, j1,
    q, r_out, width, τ_0) with kind 0: none (below the ground, or r ≤ 0), 1: narrower than a
    texel (its core's area into texel (i0, j0)), 2: the texels i0..i1 × j0..j1 around its
    ellipse (see :func:`_add_ball`)."""
    kind, i0, i1, j0, j1 = 0, 0, -1, 0, -1
    q, r_out, width, tau0 = ti.Vector([0.0, 0.0, 0.0]), 0.0, 1.0, 0.0
    if _casts(ground_h, p, r):
        q, r_out, width, tau0 = _ball(light, ground_h, p, r)
        inv = 1.0 / texel
        u, v = (q[0] - x0) * inv - 0.5, (q[2] - z0) * inv - 0.5  # in texel centres
        if 2.0 * (r_out / light[1]) < texel:
            kind = 1
            i0 = ti.math.clamp(ti.cast(ti.round(u), ti.i32), 0, nx - 1)
            j0 = ti.math.clamp(ti.cast(ti.round(v), ti.i32), 0, nz - 1)
            i1, j1 = i0, j0
        else:
            # the ellipse ρ ≤ r_out: ρ² = dᵀ(I − l_h l_hᵀ)d for a ground offset d = (dx, dz), l_h = (l_x, l_z);
            # the inverse form is I + l_h l_hᵀ / l_y², so its bounding box has the half-widths
            # r_out·sqrt(1 + l_x²/l_y²) and r_out·sqrt(1 + l_z²/l_y²) (≤ r_out / l_y; l is a unit
            # vector; padded by 1e-4 against rounding)
            kind = 2
            ex = r_out * ti.sqrt(1.0 + light[0] * light[0] / (light[1] * light[1])) * (1.0 + 1e-4) * inv
            ez = r_out * ti.sqrt(1.0 + light[2] * light[2] / (light[1] * light[1])) * (1.0 + 1e-4) * inv
            i0 = ti.max(0, ti.cast(ti.ceil(u - ex), ti.i32))
            i1 = ti.min(nx - 1, ti.cast(ti.floor(u + ex), ti.i32))
            j0 = ti.max(0, ti.cast(ti.ceil(v - ez), ti.i32))
            j1 = ti.min(nz - 1, ti.cast(ti.floor(v + ez), ti.i32))
    return kind, i0, i1, j0, j1, q, r_out, width, tau0


@ti.func
def _add(tau: ti.template(), a, b, value, owned: ti.template()):
    if ti.static(owned):  # the row is this thread's alone (_soft_bands)
        tau[a, b] += value
    else:
        ti.atomic_add(tau[a, b], value)


@ti.func
def _add_ball(light, x0, z0, texel, fp, r, a_lo, a_hi, tau: ti.template(), owned: ti.template()):
    """Add the shadow of a ball of radius r [m] with footprint fp (:func:`_footprint`) to the
    map's rows a_lo .. a_hi (see module)."""
    kind, i0, i1, j0, j1, q, r_out, width, tau0 = fp
    if kind == 1:  # narrower than a texel: its core's area into the nearest texel
        if a_lo <= i0 <= a_hi:
            o0 = 1.0 - ti.exp(-tau0)
            o = ti.min(o0 * math.pi * r * r / (light[1] * texel * texel), MAX_OCCLUSION)
            _add(tau, i0, j0, -ti.log(1.0 - o), owned)
    elif kind == 2:
        out2 = r_out * r_out * (1.0 + 1e-4)  # beyond this ρ² > r_out² surely: t = 0 there
        for a in range(ti.max(i0, a_lo), ti.min(i1, a_hi) + 1):
            for b in range(j0, j1 + 1):
                d = ti.Vector([x0 + (a + 0.5) * texel - q[0], 0.0, z0 + (b + 0.5) * texel - q[2]])
                dl = d.dot(light)
                rho2 = d.dot(d) - dl * dl  # squared distance to the shadow's axis
                if rho2 < out2:  # (a texel outside costs no square root)
                    t = ti.math.clamp((r_out - ti.sqrt(ti.max(rho2, 0.0))) / width, 0.0, 1.0)
                    if t > 0.0:
                        _add(tau, a, b, tau0 * t * t * (3.0 - 2.0 * t), owned)


@ti.kernel
def splat_balls(light: vec3, ground_h: ti.f32, x0: ti.f32, z0: ti.f32, texel: ti.f32, nx: ti.i32, nz: ti.i32,
                n: ti.i32, pos: nd_any2, rad: nd_any1, rad_stride: ti.i32, tau: ti.template()):
    """Add the soft shadows of n balls (centres (n, 3) [m], radii [m]) to the map ``tau`` (see
    module), ball by ball in parallel with atomic adds."""
    for i in range(n):
        p, r = _caster(pos, rad, rad_stride, i)
        _add_ball(light, x0, z0, texel, _footprint(light, ground_h, x0, z0, texel, nx, nz, p, r), r, 0, nx - 1,
                  tau, False)


@ti.kernel
def shadow_spans(light: vec3, ground_h: ti.f32, x0: ti.f32, z0: ti.f32, texel: ti.f32, nx: ti.i32, nz: ti.i32,
                 n: ti.i32, pos: nd_any2, rad: nd_any1, rad_stride: ti.i32, spans: nd_ivec2):
    """spans[i] = the map rows (first, last) the shadow of ball i reaches, for the band lists."""
    for i in range(n):
        p, r = _caster(pos, rad, rad_stride, i)
        kind, i0, i1, _, _, _, _, _, _ = _footprint(light, ground_h, x0, z0, texel, nx, nz, p, r)
        spans[i] = ti.Vector([i0, i1]) if kind != 0 else ti.Vector([0, -1])


@ti.kernel
def splat_bands(light: vec3, ground_h: ti.f32, x0: ti.f32, z0: ti.f32, texel: ti.f32, nx: ti.i32, nz: ti.i32,
                pos: nd_any2, rad: nd_any1, rad_stride: ti.i32, tau: ti.template(), start: ti.template(),
                items: nd_i32):
    """:func:`splat_balls` by bands of map rows (``_soft_bands``), one band per task, plain adds;
    each texel sums its balls in ball order (the atomic splat's order depends on the threads)."""
    ti.loop_config(block_dim=1)
    for band in range(start.shape[0] - 1):
        for j in range(start[band], start[band + 1]):
            k = items[j]
            p, r = _caster(pos, rad, rad_stride, k)
            _add_ball(light, x0, z0, texel, _footprint(light, ground_h, x0, z0, texel, nx, nz, p, r), r,
                      band * BAND_ROWS, band * BAND_ROWS + BAND_ROWS - 1, tau, True)


@ti.func
def _on_map(v, light, ground_h, x0, z0, inv):
    """Vertex v [m] projected along the light onto the ground, in texel units (u, v)."""
    g = v - light * (ti.max(v[1] - ground_h, 0.0) / light[1])
    return ti.Vector([(g[0] - x0) * inv, (g[2] - z0) * inv])


@ti.kernel
def raster_triangles(light: vec3, ground_h: ti.f32, x0: ti.f32, z0: ti.f32, texel: ti.f32, nx: ti.i32,
                     nz: ti.i32, nt: ti.i32, mv: nd_vec3, mt: nd_ivec3, tau: ti.template()):
    """Add the shadows of triangles 0 .. nt − 1 (vertices ``mv``, indices ``mt``): each projected
    along the light onto the ground and rasterised into the map with o = MESH_OCCLUSION."""
    inv = 1.0 / texel
    dtau = -ti.log(1.0 - MESH_OCCLUSION)
    for t in range(nt):
        pa = _on_map(mv[mt[t][0]], light, ground_h, x0, z0, inv)
        pb = _on_map(mv[mt[t][1]], light, ground_h, x0, z0, inv)
        pc = _on_map(mv[mt[t][2]], light, ground_h, x0, z0, inv)
        area = (pb[0] - pa[0]) * (pc[1] - pa[1]) - (pb[1] - pa[1]) * (pc[0] - pa[0])
        if ti.abs(area) > 1e-12:
            s = 1.0 if area > 0.0 else -1.0
            i0 = ti.max(0, ti.cast(ti.floor(ti.min(pa[0], pb[0], pc[0])), ti.i32))
            i1 = ti.min(nx - 1, ti.cast(ti.floor(ti.max(pa[0], pb[0], pc[0])), ti.i32))
            j0 = ti.max(0, ti.cast(ti.floor(ti.min(pa[1], pb[1], pc[1])), ti.i32))
            j1 = ti.min(nz - 1, ti.cast(ti.floor(ti.max(pa[1], pb[1], pc[1])), ti.i32))
            for a in range(i0, i1 + 1):
                pu = a + 0.5
                for b in range(j0, j1 + 1):
                    pv = b + 0.5
                    ea = s * ((pb[0] - pu) * (pc[1] - pv) - (pb[1] - pv) * (pc[0] - pu))
                    eb = s * ((pc[0] - pu) * (pa[1] - pv) - (pc[1] - pv) * (pa[0] - pu))
                    ec = s * ((pa[0] - pu) * (pb[1] - pv) - (pa[1] - pv) * (pb[0] - pu))
                    if ea >= 0.0 and eb >= 0.0 and ec >= 0.0:
                        ti.atomic_add(tau[a, b], dtau)


@ti.func
def read_map(tau: ti.template(), smap, nx, nz, gx, gz):
    """Optical depth τ at the ground point (gx, gz) [m]: bilinear between texel centres, 0 off
    the map.  smap = (x0, z0, 1 / texel, 0)."""
    u = (gx - smap[0]) * smap[2] - 0.5
    v = (gz - smap[1]) * smap[2] - 0.5
    iu = ti.cast(ti.floor(u), ti.i32)
    iv = ti.cast(ti.floor(v), ti.i32)
    fu, fv = u - iu, v - iv
    total = 0.0
    for k in ti.static(range(4)):
        a, b = iu + (k & 1), iv + (k >> 1)
        if 0 <= a < nx and 0 <= b < nz:
            total += tau[a, b] * (fu if k & 1 else 1.0 - fu) * (fv if k >> 1 else 1.0 - fv)
    return total


class ShadowMap:
    """The ground's shadow map (a MAP_TEXELS² f32 field, allocated once) and the frame's
    casters: ``add_balls`` keeps references to the arrays until ``splat``."""

    def __init__(self, bands: bool = False):
        self.tau = ti.field(ti.f32, shape=(MAP_TEXELS, MAP_TEXELS))
        self.bands = Bands(MAP_TEXELS) if bands else None
        """band lists for splatting without atomics (CPU), or None: the atomic splat"""
        self._chunks = np.zeros((CHUNKS, 5), np.float32)
        self.balls: list = []
        self.layout = (0.0, 0.0, 1.0, 1, 1)

    def begin(self) -> None:
        self.balls = []

    def add_balls(self, pos: np.ndarray, rad: np.ndarray) -> None:
        """pos (N, 3) f32/f64 [m]; rad (1|N,) f32 [m]."""
        self.balls.append((pos, rad))

    def splat(self, light: np.ndarray, ground_h: float, verts, tris, nt: int, mesh_pts: list) -> tuple:
        """Fit the map to the shadows of this frame's balls and the meshes' vertices
        ``mesh_pts`` ((V, 3) arrays) and splat them; returns (x0, z0, 1 / texel, 0), nx, nz."""
        lv = ti.Vector(light.tolist())
        lo, hi, area = np.full(2, np.inf), np.full(2, -np.inf), 0.0
        for pos, rad in self.balls:
            ball_bounds(lv, ground_h, len(pos), pos, rad, int(len(rad) > 1), self._chunks)
            lo = np.minimum(lo, self._chunks[:, :2].min(0))
            hi = np.maximum(hi, self._chunks[:, 2:4].max(0))
            area += float(self._chunks[:, 4].sum())
        for v in mesh_pts:
            d = np.maximum(v[:, 1] - ground_h, 0.0) / light[1]
            g = v[:, [0, 2]] - d[:, None] * light[[0, 2]]
            lo, hi = np.minimum(lo, g.min(0)), np.maximum(hi, g.max(0))
        if not np.all(hi > lo):
            return (0.0, 0.0, 1.0, 0.0), 0, 0
        ext = hi - lo
        texel = max(float(ext.max()) / (MAP_TEXELS - 2), math.sqrt(area / SPLAT_BUDGET), 1e-9)
        nx, nz = (min(MAP_TEXELS, int(np.ceil(e / texel)) + 2) for e in ext)
        x0, z0 = float(lo[0]) - texel, float(lo[1]) - texel
        clear_map(self.tau, nx, nz)
        for pos, rad in self.balls:
            args = (lv, ground_h, x0, z0, texel, nx, nz)
            if self.bands is not None and len(pos) <= MAX_BANDED:
                shadow_spans(*args, len(pos), pos, rad, int(len(rad) > 1), self.bands.spans(len(pos)))
                self.bands.list(len(pos))
                with task_per_iteration():
                    splat_bands(*args, pos, rad, int(len(rad) > 1), self.tau, self.bands.start, self.bands.items)
            else:
                splat_balls(*args, len(pos), pos, rad, int(len(rad) > 1), self.tau)
        if nt:
            raster_triangles(lv, ground_h, x0, z0, texel, nx, nz, nt, verts, tris, self.tau)
        self.balls = []
        return (x0, z0, 1.0 / texel, 0.0), nx, nz
