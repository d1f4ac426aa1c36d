"""Shading kernel of the software renderer: the per-pixel compose pass that turns the
visibility buffer, and the transparent layer (``_trans_layer``), into uint8 RGB.

With supersampling (aa > 1) the pass is *adaptive* by default: an output pixel whose
aa × aa samples all see the same thing is shaded with less work, and only the others
(edges: different primitives, the floor meeting a ball, a checker line) shade every
sample.  The cases, per output pixel:

- every sample sees the same ball (and the floor is behind all of them): the ball's
  Lambert shade is evaluated at every sample, as the full pass does (exact), but the
  floor and its shadow are not looked at;
- every sample sees the same triangle or line: shaded once, at the pixel's centre
  (the point on the triangle's plane seen through it);
- every sample sees the floor (nothing opaque in front), and all of the sample grid's
  four corners lie in one checker tile: the floor is shaded once, at the centre;
- every sample sees the sky: the background;
- otherwise every sample is shaded (a box filter of the full shading).

A shade evaluated once differs from the mean of its samples only by the shading's
variation across one pixel (the checker's distance fade, a mesh's interpolated normal);
``tests/test_shading.py`` bounds it against ``adaptive = False`` (the full pass)."""
import taichi as ti

from .common import (
    AMBIENT,
    DIFFUSE,
    INDEX_BITS,
    MAX_ITEMS,
    TAG_PARTICLE,
    TAG_TRIANGLE,
    cam_t,
    ground_depth,
    nd_ivec3,
    nd_vec3,
    nd_vec4,
    over_layer,
    pixel_ray,
    row,
    vec3,
    vec4,
    vis_read,
    vis_reset,
)
from .shadow import read_map


@ti.func
def _lambert(c, n, l):
    return c * (AMBIENT + DIFFUSE * ti.max(0.0, n.dot(l)))


@ti.func
def _ball(scr: ti.template(), scol: ti.template(), idx, x, y, lv):
    """Lambert shade of ball idx at sample (x, y): view-space normal (n_x, n_y, sqrt(1 − n_x² − n_y²))
    from the offset to its screen centre over its radius [px]; lv: the light in view coordinates."""
    s = scr[idx]
    nx = (x + 0.5 - s[0]) / s[2]
    ny = (s[1] - (y + 0.5)) / s[2]
    nz = ti.sqrt(ti.max(0.0, 1.0 - nx * nx - ny * ny))
    return _lambert(scol[idx], ti.Vector([nx, ny, nz]), lv)


@ti.func
def _triangle(mv: ti.template(), mn: ti.template(), mc: ti.template(), mt: ti.template(), mb: ti.template(),
              idx, eye, ray, z, light):
    """Phong shade of triangle idx at the point eye + z·ray [m]: barycentric weights interpolate the
    vertex normals and colours; the back side shows its own colour, lit by the flipped normal."""
    ia, ib, ic = mt[idx][0], mt[idx][1], mt[idx][2]
    pa, pb, pc = mv[ia], mv[ib], mv[ic]
    p = eye + z * ray
    fn = (pb - pa).cross(pc - pa)
    inv = 1.0 / ti.max(fn.dot(fn), 1e-30)
    wa = (pc - pb).cross(p - pb).dot(fn) * inv
    wb = (pa - pc).cross(p - pc).dot(fn) * inv
    wc = 1.0 - wa - wb
    nrm = (wa * mn[ia].normalized(1e-20) + wb * mn[ib].normalized(1e-20)
           + wc * mn[ic].normalized(1e-20)).normalized(1e-20)
    col = wa * mc[ia] + wb * mc[ib] + wc * mc[ic]
    if fn.dot(ray) > 0.0:  # the camera sees the back: its colour, lit by the flipped normal
        nrm = -nrm
        if mb[idx][0] >= 0.0:
            col = mb[idx]
    return _lambert(col, nrm, light)


@ti.func
def _plane_depth(mv: ti.template(), mt: ti.template(), idx, eye, ray):
    """Ray parameter (= view depth) where eye + z·ray meets the plane of triangle idx."""
    pa = mv[mt[idx][0]]
    fn = (mv[mt[idx][1]] - pa).cross(mv[mt[idx][2]] - pa)
    d = fn.dot(ray)
    return (pa - eye).dot(fn) / (d if ti.abs(d) > 1e-30 else 1e-30)


@ti.func
def _tile(eye, ray, zg, inv_tile):
    """Checker tile (i, k) of the ground point eye + zg·ray."""
    return ti.Vector([ti.cast(ti.floor((eye[0] + zg * ray[0]) * inv_tile), ti.i32),
                      ti.cast(ti.floor((eye[2] + zg * ray[2]) * inv_tile), ti.i32)])


@ti.func
def _floor(cam, eye, ray, zg, ground_h, ground_c, ground_checker, inv_tile, light, shadow_on: ti.template(), sun):
    """Shade of the ground point eye + zg·ray: checker faded where a pixel covers about a tile,
    lit through the shadows: the fraction sun = e^(−tau) of the key light arrives."""
    gc = ground_c
    if ground_checker:
        t = _tile(eye, ray, zg, inv_tile)
        odd = (t[0] + t[1]) & 1
        # fade the checker where one pixel covers about a tile (far away, grazing view):
        # footprint = distance / focal / sin(grazing angle), in tiles
        footprint = zg * ray.dot(ray) / (cam[0, 3] * ti.max(ti.abs(ray[1]), 1e-12)) * inv_tile
        contrast = ti.math.clamp(1.5 - footprint, 0.0, 1.0)
        gc = ground_c * (0.85 + (-0.15 if odd else 0.15) * contrast)
    gn = vec3(0.0, 1.0 if eye[1] >= ground_h else -1.0, 0.0)
    c = vec3(0.0)
    if ti.static(shadow_on):  # the key light reaches the ground through e^(-tau)
        c = gc * (AMBIENT + DIFFUSE * ti.max(0.0, gn.dot(light)) * sun)
    else:
        c = _lambert(gc, gn, light)
    return c


@ti.kernel
def compose(vmode: ti.template(), vis: ti.template(), zbuf: ti.template(), cam: cam_t, bg: vec3, light: vec3,
            out: ti.types.ndarray(dtype=ti.types.vector(3, ti.u8), ndim=2), scr: nd_vec4, scol: nd_vec3, mv: nd_vec3, mn: nd_vec3,
            mc: nd_vec3, mt: nd_ivec3, mb: nd_vec3, lcol: nd_vec3, ground_on: ti.template(), ground_h: ti.f32,
            ground_c: vec3, ground_checker: ti.i32, ground_tile: ti.f32, trans_on: ti.template(),
            acc: ti.template(), add: ti.template(), logt: ti.template(), shadow_on: ti.template(),
            tau: ti.template(), smap: vec4, snx: ti.i32, snz: ti.i32, aa: ti.template(), adaptive: ti.template()):
    """Shade the visibility buffer, add the ground (lit through the shadows' optical depth
    read from the shadow map ``tau``, snx × snz texels placed by ``smap``; see
    ``_soft_shadow``) and the transparent layers, and write ``out`` (H, W, 3) uint8: each
    output pixel is the mean of its aa × aa samples (the buffers are (aa·H, aa·W)), each
    clamped to [0, 1] first (a box filter of what a display shows); ``adaptive``: shade
    uniform pixels once (see module).  Leaves the visibility and transparency buffers cleared."""
    right, up, fwd, eye = row(cam, 0), row(cam, 1), row(cam, 2), row(cam, 3)
    lv = ti.Vector([light.dot(right), light.dot(up), -light.dot(fwd)])  # light in view coordinates
    inv_tile = 1.0 / ground_tile
    n_s = ti.static(aa * aa)
    half = ti.static((aa - 1) / 2)  # the corner samples' offset from the pixel's centre, in samples
    dxr, dyr = right / cam[0, 3], -up / cam[0, 3]  # the pixel ray's change per sample to the right, down
    dh = ground_h - eye[1]  # the floor's height over the eye: the ray meets it at t = dh / ray_y
    for yo, xo in ti.ndrange(vis.shape[0] // aa, vis.shape[1] // aa):
        xc, yc = (xo + 0.5) * aa - 0.5, (yo + 0.5) * aa - 0.5  # the pixel's centre, in sample indices
        ray_c = pixel_ray(cam, xc, yc)
        zc = ground_depth(cam, ray_c, ground_h) if ti.static(ground_on) else ti.math.inf
        # per sample: what the visibility buffer holds and whether the floor is in front of it
        hits = ti.Vector([0] * n_s)
        zs = ti.Vector([0.0] * n_s)
        items = ti.Vector([0] * n_s)
        floors = ti.Vector([0] * n_s)
        zgs = ti.Vector([0.0] * n_s)  # the floor's depth at each sample
        for sample in ti.static(range(n_s)):
            y = yo * aa + sample // aa if ti.static(aa > 1) else yo
            x = xo * aa + sample % aa if ti.static(aa > 1) else xo
            hit, z, tag, idx = vis_read(vmode, vis, zbuf, y, x)
            vis_reset(vmode, vis, zbuf, y, x)
            hits[sample], zs[sample], items[sample] = hit, z, (tag << INDEX_BITS) | idx
            if ti.static(ground_on and adaptive and aa > 1):
                # to classify only (no division): near < t = dh / ry < z, ry affine in the sample's offset
                ry = ray_c[1] + (sample % aa - half) * dxr[1] + (sample // aa - half) * dyr[1]
                zf = z if hit else 1e30
                floors[sample] = ti.cast((dh * ry > 0.0) & (ti.abs(ry) > 1e-12) & (ti.abs(dh) > cam[3, 3] * ti.abs(ry))
                                         & (ti.abs(dh) < zf * ti.abs(ry)), ti.i32)
            elif ti.static(ground_on):
                zgs[sample] = ground_depth(cam, pixel_ray(cam, x, y), ground_h)
                floors[sample] = ti.cast(zgs[sample] < z, ti.i32)
        kind = 0  # 0: shade every sample, 1: one ball, 2: one triangle or line, 3: the floor, 4: the sky
        if ti.static(adaptive and aa > 1):
            same_item, all_floor, no_floor, any_hit = 1, 1, 1, 0
            for sample in ti.static(range(n_s)):
                same_item &= hits[sample] & ti.cast(items[sample] == items[0], ti.i32)
                all_floor &= floors[sample]
                no_floor &= 1 - floors[sample]
                any_hit |= hits[sample]
            if same_item and no_floor:
                kind = 1 if (items[0] >> INDEX_BITS) == TAG_PARTICLE else 2
            elif all_floor:
                kind = 3 if zc < ti.math.inf else 0
                # no checker left at any sample where the fade's footprint |dh|·|ray|²/(f·ry²) per tile
                # is ≥ 1.5 everywhere: |ray|² ≥ 1 and |ry| ≤ |ry_c| + half·(|∂ry/∂x| + |∂ry/∂y|)
                ry_max = ti.abs(ray_c[1]) + half * (ti.abs(dxr[1]) + ti.abs(dyr[1]))
                faded = ti.abs(dh) * inv_tile >= 1.5 * cam[0, 3] * ry_max * ry_max
                if ground_checker and kind == 3 and not faded:
                    # every sample in the centre's tile [k, k + 1)·tile along x and z: the ground point's
                    # g − X = N / ry with N = (eye − X)·ry + dh·r affine in the sample's offset, so N's
                    # extremes over the samples are at the corners, N_c ± half·(|∂N/∂x| + |∂N/∂y|)
                    sg = 1.0 if dh > 0.0 else -1.0  # = sign(ry) at every sample that sees the floor
                    tile = _tile(eye, ray_c, zc, inv_tile)
                    for a in ti.static(range(2)):
                        ax = ti.static(2 * a)  # x, then z
                        for side in ti.static(range(2)):
                            e = eye[ax] - (tile[a] + side) * ground_tile
                            n_c = sg * (e * ray_c[1] + dh * ray_c[ax])
                            spread = half * (ti.abs(e * dxr[1] + dh * dxr[ax]) + ti.abs(e * dyr[1] + dh * dyr[ax]))
                            if (n_c - spread <= 0.0) if ti.static(side == 0) else (n_c + spread >= 0.0):
                                kind = 0
            elif no_floor and not any_hit:
                kind = 4
        sun = 1.0  # e^(−τ) of the shadow's optical depth τ, read once per output pixel at its centre (shadows are soft)
        if ti.static(shadow_on):
            if zc < ti.math.inf and kind != 1 and kind != 2 and kind != 4 and floors.sum() > 0:
                sun = ti.exp(-read_map(tau, smap, snx, snz, eye[0] + zc * ray_c[0], eye[2] + zc * ray_c[2]))
        once = bg  # the shade of a uniform pixel (kinds 2, 3, 4)
        if kind == 2:
            idx = items[0] & (MAX_ITEMS - 1)
            if (items[0] >> INDEX_BITS) == TAG_TRIANGLE:
                once = _triangle(mv, mn, mc, mt, mb, idx, eye, ray_c, _plane_depth(mv, mt, idx, eye, ray_c), light)
            else:
                once = lcol[idx]
        elif kind == 3:
            once = _floor(cam, eye, ray_c, zc, ground_h, ground_c, ground_checker, inv_tile, light, shadow_on, sun)
        total = vec3(0.0)
        done = 0
        if ti.static(not trans_on):
            if kind >= 2:
                total, done = n_s * ti.math.clamp(once, 0.0, 1.0), 1
        if not done:
            for sample in ti.static(range(n_s)):  # unrolled: aa = 1 compiles to the plain loop
                y = yo * aa + sample // aa if ti.static(aa > 1) else yo
                x = xo * aa + sample % aa if ti.static(aa > 1) else xo
                c = once
                if kind == 1:
                    c = _ball(scr, scol, items[0] & (MAX_ITEMS - 1), x, y, lv)
                elif kind == 0:
                    c = bg
                    z, tag, idx = zs[sample], items[sample] >> INDEX_BITS, items[sample] & (MAX_ITEMS - 1)
                    if hits[sample]:
                        if tag == TAG_PARTICLE:
                            c = _ball(scr, scol, idx, x, y, lv)
                        elif tag == TAG_TRIANGLE:
                            c = _triangle(mv, mn, mc, mt, mb, idx, eye, pixel_ray(cam, x, y), z, light)
                        else:
                            c = lcol[idx]
                    if ti.static(ground_on):
                        ray = pixel_ray(cam, x, y)
                        zg, seen = zgs[sample], floors[sample]
                        if ti.static(adaptive and aa > 1):  # the floor's depth where the classification saw it
                            if seen:
                                zg = ground_depth(cam, ray, ground_h)
                                seen = ti.cast(zg < z, ti.i32)
                        if seen:
                            c = _floor(cam, eye, ray, zg, ground_h, ground_c, ground_checker, inv_tile, light,
                                       shadow_on, sun)
                if ti.static(trans_on):
                    c = over_layer(c, acc, add, logt, y, x)
                total += ti.math.clamp(c, 0.0, 1.0)
        out[yo, xo] = ti.cast(total * (255.0 / n_s) + 0.5, ti.u8)
