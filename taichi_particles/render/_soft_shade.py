"""Shading kernel of the software renderer: the per-pixel compose pass that turns the
visibility buffer, and the transparent layer (``_trans_layer``), into uint8 RGB."""
import taichi as ti

from ._soft_shadow import read_map
from ._soft_common import (over_layer, AMBIENT, DIFFUSE, TAG_PARTICLE, TAG_TRIANGLE, cam_t, ground_depth, nd_ivec3, nd_vec3,
                           nd_vec4, pixel_ray, row, vec3, vec4, vis_read, vis_reset)


@ti.func
def _lambert(c, n, l):
    return c * (AMBIENT + DIFFUSE * ti.max(0.0, n.dot(l)))


@ti.kernel
def compose(vmode: ti.template(), vis: ti.template(), zbuf: ti.template(), cam: cam_t, bg: vec3, light: vec3,
            out: ti.types.ndarray(dtype=ti.u8, ndim=3), scr: nd_vec4, scol: nd_vec3, mv: nd_vec3, mn: nd_vec3,
            mc: nd_vec3, mt: nd_ivec3, mb: nd_vec3, lcol: nd_vec3, ground_on: ti.template(), ground_h: ti.f32,
            ground_c: vec3, ground_checker: ti.i32, ground_tile: ti.f32, trans_on: ti.template(),
            acc: ti.template(), add: ti.template(), logt: ti.template(), shadow_on: ti.template(),
            tau: ti.template(), smap: vec4, snx: ti.i32, snz: ti.i32, aa: ti.template()):
    """Shade the visibility buffer, add the ground (lit through the shadows' optical depth
    read from the shadow map ``tau``, snx × snz texels placed by ``smap``; see
    ``_soft_shadow``) and the transparent layers, and write ``out`` (H, W, 3) uint8: each
    output pixel is the mean of its aa × aa samples (the buffers are (aa·H, aa·W)), each
    clamped to [0, 1] first (a box filter of what a display shows).  Leaves the
    visibility and transparency buffers cleared."""
    right, up, fwd, eye = row(cam, 0), row(cam, 1), row(cam, 2), row(cam, 3)
    lv = ti.Vector([light.dot(right), light.dot(up), -light.dot(fwd)])  # light in view coordinates
    inv_tile = 1.0 / ground_tile
    for yo, xo in ti.ndrange(vis.shape[0] // aa, vis.shape[1] // aa):
        total = vec3(0.0)
        tau_g = 0.0  # the shadow's optical depth, read once per output pixel at its centre (shadows are soft)
        if ti.static(shadow_on):
            ray_c = pixel_ray(cam, (xo + 0.5) * aa - 0.5, (yo + 0.5) * aa - 0.5)
            zc = ground_depth(cam, ray_c, ground_h)
            if zc < ti.math.inf:
                tau_g = read_map(tau, smap, snx, snz, eye[0] + zc * ray_c[0], eye[2] + zc * ray_c[2])
        for sample in ti.static(range(aa * aa)):  # unrolled: aa = 1 compiles to the plain loop
            y = yo * aa + sample // aa if ti.static(aa > 1) else yo
            x = xo * aa + sample % aa if ti.static(aa > 1) else xo
            hit, z, tag, idx = vis_read(vmode, vis, zbuf, y, x)
            vis_reset(vmode, vis, zbuf, y, x)
            c = bg
            if hit:
                if tag == TAG_PARTICLE:
                    s = scr[idx]
                    nx = (x + 0.5 - s[0]) / s[2]
                    ny = (s[1] - (y + 0.5)) / s[2]
                    nz = ti.sqrt(ti.max(0.0, 1.0 - nx * nx - ny * ny))
                    c = _lambert(scol[idx], ti.Vector([nx, ny, nz]), lv)
                elif tag == TAG_TRIANGLE:
                    ia, ib, ic = mt[idx][0], mt[idx][1], mt[idx][2]
                    pa, pb, pc = mv[ia], mv[ib], mv[ic]
                    ray = pixel_ray(cam, x, y)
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
                    c = _lambert(col, nrm, light)
                else:
                    c = lcol[idx]
            if ti.static(ground_on):
                ray = pixel_ray(cam, x, y)
                zg = ground_depth(cam, ray, ground_h)
                if zg < z:
                    gc = ground_c
                    if ground_checker:
                        gx = (eye[0] + zg * ray[0]) * inv_tile
                        gz = (eye[2] + zg * ray[2]) * inv_tile
                        odd = (ti.cast(ti.floor(gx), ti.i32) + ti.cast(ti.floor(gz), ti.i32)) & 1
                        # fade the checker where one pixel covers about a tile (far away, grazing view):
                        # footprint = distance / focal / sin(grazing angle), in tiles
                        footprint = zg * ray.dot(ray) / (cam[0, 3] * ti.max(ti.abs(ray[1]), 1e-12)) * inv_tile
                        contrast = ti.math.clamp(1.5 - footprint, 0.0, 1.0)
                        gc = ground_c * (0.85 + (-0.15 if odd else 0.15) * contrast)
                    gn = vec3(0.0, 1.0 if eye[1] >= ground_h else -1.0, 0.0)
                    if ti.static(shadow_on):  # the key light reaches the ground through e^(-tau)
                        c = gc * (AMBIENT + DIFFUSE * ti.max(0.0, gn.dot(light)) * ti.exp(-tau_g))
                    else:
                        c = _lambert(gc, gn, light)
            if ti.static(trans_on):
                c = over_layer(c, acc, add, logt, y, x)
            total += ti.math.clamp(c, 0.0, 1.0)
        for k in ti.static(range(3)):
            out[yo, xo, k] = ti.cast(total[k] * (255.0 / (aa * aa)) + 0.5, ti.u8)
