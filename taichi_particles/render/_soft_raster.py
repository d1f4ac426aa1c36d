"""Taichi kernels of the software renderer.

Opaque geometry uses a visibility buffer: every opaque particle, triangle and
line pixel does ``atomic_min`` on one int64 per pixel holding
``(depth bits << 32) | (tag << 30) | index``.  Positive float32 depths compare
like their bit patterns, so the minimum is the nearest surface and ties break
deterministically by index.  One per-pixel pass (``compose``) then decodes the
winner, shades it, adds the ground plane, composites the transparent
accumulators and writes uint8 RGB.  Rasterising is therefore a single parallel
loop over primitives (each splats its own screen bounding box), shading a
single parallel loop over pixels.

Camera parameters travel as a (4, 4) f32 matrix argument (see
``Camera.kernel_params``), so a moving camera never recompiles anything.
"""

import taichi as ti

EMPTY = (1 << 63) - 1  # visibility key of a pixel with no opaque geometry
TAG_PARTICLE, TAG_TRIANGLE, TAG_LINE = 0, 1, 2
INDEX_BITS = 30
MAX_ITEMS = 1 << INDEX_BITS
AMBIENT, DIFFUSE = 0.25, 0.75
MIN_SPLAT_PX = 0.7072  # a disc this big always covers the pixel holding its centre

vec3 = ti.math.vec3
vec4 = ti.math.vec4
cam_t = ti.types.matrix(4, 4, ti.f32)
nd_vec3 = ti.types.ndarray(dtype=vec3, ndim=1)
nd_vec4 = ti.types.ndarray(dtype=vec4, ndim=1)
nd_f32 = ti.types.ndarray(dtype=ti.f32, ndim=1)
nd_i32 = ti.types.ndarray(dtype=ti.i32, ndim=1)
nd_ivec3 = ti.types.ndarray(dtype=ti.math.ivec3, ndim=1)
nd_any1 = ti.types.ndarray(ndim=1)
nd_any2 = ti.types.ndarray(ndim=2)


@ti.func
def _row(cam: ti.template(), r: ti.template()):
    return ti.Vector([cam[r, 0], cam[r, 1], cam[r, 2]])


@ti.func
def _view(cam, p):
    """World point -> (x_view, y_view, depth) with depth along the forward axis."""
    v = p - _row(cam, 3)
    return ti.Vector([v.dot(_row(cam, 0)), v.dot(_row(cam, 1)), v.dot(_row(cam, 2))])


@ti.func
def _screen(cam, v):
    """View coordinates -> (pixel x, pixel y (down), depth); needs depth > 0."""
    f = cam[0, 3]
    return ti.Vector([cam[1, 3] + v[0] / v[2] * f, cam[2, 3] - v[1] / v[2] * f, v[2]])


@ti.func
def _ray(cam, x, y):
    """Direction through pixel (x, y) (integer indices), scaled so its forward component is 1:
    a point at view depth z on this ray is eye + z * ray."""
    f = cam[0, 3]
    px = (x + 0.5 - cam[1, 3]) / f
    py = (cam[2, 3] - (y + 0.5)) / f
    return _row(cam, 2) + px * _row(cam, 0) + py * _row(cam, 1)


@ti.func
def _key(z, tag, index):
    bits = ti.cast(ti.bit_cast(ti.cast(z, ti.f32), ti.i32), ti.i64)
    return (bits << 32) | (ti.cast(tag, ti.i64) << INDEX_BITS) | ti.cast(index, ti.i64)


@ti.func
def _key_depth(key):
    return ti.bit_cast(ti.cast(key >> 32, ti.i32), ti.f32)


@ti.func
def _write(vis: ti.template(), y, x, key):
    if key < vis[y, x]:  # plain read first: most covered pixels lose, skip the atomic
        ti.atomic_min(vis[y, x], key)


@ti.func
def _bbox(sx, sy, r, w, h):
    x0 = ti.max(0, ti.cast(ti.floor(sx - r), ti.i32))
    x1 = ti.min(w - 1, ti.cast(ti.floor(sx + r), ti.i32))
    y0 = ti.max(0, ti.cast(ti.floor(sy - r), ti.i32))
    y1 = ti.min(h - 1, ti.cast(ti.floor(sy + r), ti.i32))
    return x0, x1, y0, y1


@ti.func
def _ground_depth(cam, ray, height):
    """View depth where the pixel ray meets the plane y = height, or +inf."""
    z = ti.math.inf
    ey = cam[3, 1]
    if ti.abs(ray[1]) > 1e-12:
        t = (height - ey) / ray[1]
        if t > cam[3, 3]:
            z = t
    return z


@ti.kernel
def clear_vis(vis: ti.template()):
    for y, x in vis:
        vis[y, x] = ti.i64(EMPTY)


@ti.kernel
def clear_trans(acc: ti.template(), add: ti.template(), logt: ti.template()):
    for y, x in acc:
        acc[y, x] = vec4(0.0)
        add[y, x] = vec3(0.0)
        logt[y, x] = 0.0


@ti.kernel
def splat_opaque(vis: ti.template(), cam: cam_t, n: ti.i32, offset: ti.i32,
                 pos: nd_any2, col: nd_any2, col_stride: ti.i32, rad: nd_any1, rad_stride: ti.i32,
                 scr: nd_vec4, scol: nd_vec3):
    """Splat n lit spheres; stores (screen x, y, radius px, depth) and colour per sphere for shading."""
    w, h = vis.shape[1], vis.shape[0]
    for i in range(n):
        p = ti.Vector([pos[i, 0], pos[i, 1], pos[i, 2]], ti.f32)
        r = ti.cast(rad[i * rad_stride], ti.f32)
        scol[offset + i] = ti.Vector([col[i * col_stride, 0], col[i * col_stride, 1], col[i * col_stride, 2]],
                                     ti.f32)
        v = _view(cam, p)
        scr[offset + i] = vec4(0.0, 0.0, 1.0, -1.0)
        if v[2] > cam[3, 3] and r > 0.0:
            s = _screen(cam, v)
            rc = ti.max(r / v[2] * cam[0, 3], MIN_SPLAT_PX)
            scr[offset + i] = vec4(s[0], s[1], rc, v[2])
            x0, x1, y0, y1 = _bbox(s[0], s[1], rc, w, h)
            inv = 1.0 / (rc * rc)
            for y in range(y0, y1 + 1):
                dy = y + 0.5 - s[1]
                for x in range(x0, x1 + 1):
                    dx = x + 0.5 - s[0]
                    d2 = (dx * dx + dy * dy) * inv
                    if d2 <= 1.0:
                        _write(vis, y, x, _key(v[2] - r * ti.sqrt(1.0 - d2), TAG_PARTICLE, offset + i))


@ti.kernel
def append_transparent(n: ti.i32, offset: ti.i32, mode: ti.i32,
                       pos: nd_any2, col: nd_any2, col_stride: ti.i32, rad: nd_any1, rad_stride: ti.i32,
                       alpha: nd_any1, alpha_stride: ti.i32,
                       tpos: nd_vec3, tcol: nd_vec4, trad: nd_f32, tmode: nd_i32):
    """Queue transparent particles (drawn at end of frame, after all opaque geometry)."""
    for i in range(n):
        j = offset + i
        tpos[j] = ti.Vector([pos[i, 0], pos[i, 1], pos[i, 2]], ti.f32)
        tcol[j] = ti.Vector([col[i * col_stride, 0], col[i * col_stride, 1], col[i * col_stride, 2],
                             alpha[i * alpha_stride]], ti.f32)
        trad[j] = ti.cast(rad[i * rad_stride], ti.f32)
        tmode[j] = mode


@ti.kernel
def splat_transparent(vis: ti.template(), cam: cam_t, n: ti.i32, ground_on: ti.i32, ground_h: ti.f32,
                      tpos: nd_vec3, tcol: nd_vec4, trad: nd_f32, tmode: nd_i32,
                      acc: ti.template(), add: ti.template(), logt: ti.template()):
    """Soft discs (weight 1 - d^2) depth-tested against opaque geometry and the ground, no depth write.

    mode 0 (additive): add += rgb * a.  mode 1 (alpha): weighted-average OIT
    (Bavoil & Myers 2008): acc += (rgb * a, a), log T += log(1 - a); compose
    uses the mean colour with the exact total transmittance T = prod(1 - a).
    """
    w, h = vis.shape[1], vis.shape[0]
    for i in range(n):
        v = _view(cam, tpos[i])
        r = trad[i]
        if v[2] > cam[3, 3] and r > 0.0:
            s = _screen(cam, v)
            rc = ti.max(r / v[2] * cam[0, 3], MIN_SPLAT_PX)
            c = tcol[i]
            x0, x1, y0, y1 = _bbox(s[0], s[1], rc, w, h)
            inv = 1.0 / (rc * rc)
            for y in range(y0, y1 + 1):
                dy = y + 0.5 - s[1]
                for x in range(x0, x1 + 1):
                    dx = x + 0.5 - s[0]
                    d2 = (dx * dx + dy * dy) * inv
                    if d2 <= 1.0:
                        zo = ti.math.inf
                        key = vis[y, x]
                        if key != ti.i64(EMPTY):
                            zo = _key_depth(key)
                        if ground_on:
                            zo = ti.min(zo, _ground_depth(cam, _ray(cam, x, y), ground_h))
                        if v[2] - r * ti.sqrt(1.0 - d2) < zo:
                            a = c[3] * (1.0 - d2)
                            if tmode[i] == 0:
                                add[y, x] += c.xyz * a
                            else:
                                a = ti.min(a, 0.999)
                                acc[y, x] += vec4(c.xyz * a, a)
                                logt[y, x] += ti.log(1.0 - a)


@ti.kernel
def append_mesh(nv: ti.i32, voff: ti.i32, nt: ti.i32, toff: ti.i32,
                verts: nd_any2, col: nd_any2, col_stride: ti.i32, tris: nd_any2,
                mv: nd_vec3, mn: nd_vec3, mc: nd_vec3, mt: nd_ivec3):
    """Copy a mesh into the frame's mesh buffers and accumulate area-weighted vertex normals."""
    for i in range(nv):
        mv[voff + i] = ti.Vector([verts[i, 0], verts[i, 1], verts[i, 2]], ti.f32)
        mc[voff + i] = ti.Vector([col[i * col_stride, 0], col[i * col_stride, 1], col[i * col_stride, 2]],
                                 ti.f32)
        mn[voff + i] = vec3(0.0)
    for t in range(nt):
        mt[toff + t] = ti.Vector([tris[t, 0], tris[t, 1], tris[t, 2]], ti.i32) + voff
    for t in range(nt):
        ia, ib, ic = mt[toff + t][0], mt[toff + t][1], mt[toff + t][2]
        fn = (mv[ib] - mv[ia]).cross(mv[ic] - mv[ia])
        mn[ia] += fn
        mn[ib] += fn
        mn[ic] += fn


@ti.kernel
def raster_triangles(vis: ti.template(), cam: cam_t, nt: ti.i32, toff: ti.i32, mv: nd_vec3, mt: nd_ivec3):
    """Rasterise triangles (screen-space edge functions, depth interpolated as 1/z).
    Triangles with a vertex closer than the near distance are skipped (no clipping)."""
    w, h = vis.shape[1], vis.shape[0]
    for k in range(nt):
        t = toff + k
        ia, ib, ic = mt[t][0], mt[t][1], mt[t][2]
        a = _view(cam, mv[ia])
        b = _view(cam, mv[ib])
        c = _view(cam, mv[ic])
        near = cam[3, 3]
        if a[2] > near and b[2] > near and c[2] > near:
            pa, pb, pc = _screen(cam, a), _screen(cam, b), _screen(cam, c)
            area = (pb[0] - pa[0]) * (pc[1] - pa[1]) - (pb[1] - pa[1]) * (pc[0] - pa[0])
            if ti.abs(area) > 1e-12:
                x0 = ti.max(0, ti.cast(ti.floor(ti.min(pa[0], pb[0], pc[0])), ti.i32))
                x1 = ti.min(w - 1, ti.cast(ti.floor(ti.max(pa[0], pb[0], pc[0])), ti.i32))
                y0 = ti.max(0, ti.cast(ti.floor(ti.min(pa[1], pb[1], pc[1])), ti.i32))
                y1 = ti.min(h - 1, ti.cast(ti.floor(ti.max(pa[1], pb[1], pc[1])), ti.i32))
                inv_area = 1.0 / area
                for y in range(y0, y1 + 1):
                    py = y + 0.5
                    for x in range(x0, x1 + 1):
                        px = x + 0.5
                        wa = ((pb[0] - px) * (pc[1] - py) - (pb[1] - py) * (pc[0] - px)) * inv_area
                        wb = ((pc[0] - px) * (pa[1] - py) - (pc[1] - py) * (pa[0] - px)) * inv_area
                        wc = 1.0 - wa - wb
                        if wa >= 0.0 and wb >= 0.0 and wc >= 0.0:
                            z = 1.0 / (wa / pa[2] + wb / pb[2] + wc / pc[2])
                            _write(vis, y, x, _key(z, TAG_TRIANGLE, t))


@ti.kernel
def raster_lines(vis: ti.template(), cam: cam_t, n: ti.i32, offset: ti.i32, width: ti.i32,
                 pa: nd_any2, pb: nd_any2, col: nd_any2, col_stride: ti.i32, lcol: nd_vec3):
    """Rasterise segments ``width`` pixels thick (DDA along the major axis), clipped to the near
    plane and to the screen; depth is interpolated as 1/z."""
    w, h = vis.shape[1], vis.shape[0]
    for i in range(n):
        lcol[offset + i] = ti.Vector([col[i * col_stride, 0], col[i * col_stride, 1], col[i * col_stride, 2]],
                                     ti.f32)
        a = _view(cam, ti.Vector([pa[i, 0], pa[i, 1], pa[i, 2]], ti.f32))
        b = _view(cam, ti.Vector([pb[i, 0], pb[i, 1], pb[i, 2]], ti.f32))
        near = cam[3, 3]
        if a[2] > near or b[2] > near:
            if a[2] < near:
                a = b + (a - b) * ((b[2] - near) / (b[2] - a[2]))
            if b[2] < near:
                b = a + (b - a) * ((a[2] - near) / (a[2] - b[2]))
            sa, sb = _screen(cam, a), _screen(cam, b)
            d = sb - sa
            d[2] = 1.0 / sb[2] - 1.0 / sa[2]  # screen-space interpolation of 1/z
            # Liang-Barsky clip of the parametric segment sa + t d, t in [0, 1], to the padded screen
            t0, t1 = 0.0, 1.0
            pad = ti.cast(width, ti.f32)
            for axis in ti.static(range(2)):
                lo, hi = -pad, (w if axis == 0 else h) + pad
                if ti.abs(d[axis]) < 1e-12:
                    if sa[axis] < lo or sa[axis] > hi:
                        t0 = 2.0
                else:
                    ta = (lo - sa[axis]) / d[axis]
                    tb = (hi - sa[axis]) / d[axis]
                    t0 = ti.max(t0, ti.min(ta, tb))
                    t1 = ti.min(t1, ti.max(ta, tb))
            if t0 <= t1:
                iz0 = 1.0 / sa[2]
                p0 = sa + t0 * d
                p1 = sa + t1 * d
                major = 0 if ti.abs(p1[0] - p0[0]) >= ti.abs(p1[1] - p0[1]) else 1
                steps = ti.cast(ti.ceil(ti.max(ti.abs(p1[0] - p0[0]), ti.abs(p1[1] - p0[1]))), ti.i32) + 1
                for s in range(steps):
                    u = t0 + (t1 - t0) * (s / ti.max(steps - 1, 1))
                    px = sa[0] + u * d[0]
                    py = sa[1] + u * d[1]
                    z = 1.0 / (iz0 + u * d[2])
                    for k in range(width):
                        o = k - 0.5 * (width - 1)
                        x = ti.cast(ti.floor(px + (o if major == 1 else 0.0)), ti.i32)
                        y = ti.cast(ti.floor(py + (o if major == 0 else 0.0)), ti.i32)
                        if 0 <= x < w and 0 <= y < h:
                            _write(vis, y, x, _key(z, TAG_LINE, offset + i))


@ti.func
def _lambert(c, n, l):
    return c * (AMBIENT + DIFFUSE * ti.max(0.0, n.dot(l)))


@ti.kernel
def compose(vis: ti.template(), cam: cam_t, bg: vec3, light: vec3, out: ti.types.ndarray(dtype=ti.u8, ndim=3),
            scr: nd_vec4, scol: nd_vec3, mv: nd_vec3, mn: nd_vec3, mc: nd_vec3, mt: nd_ivec3, lcol: nd_vec3,
            ground_on: ti.template(), ground_h: ti.f32, ground_c: vec3, ground_checker: ti.i32,
            ground_tile: ti.f32, trans_on: ti.template(), acc: ti.template(), add: ti.template(),
            logt: ti.template()):
    """Shade the visibility buffer, add ground and transparent layers, write uint8 RGB;
    resets the visibility and transparency buffers for the next frame."""
    right, up, fwd, eye = _row(cam, 0), _row(cam, 1), _row(cam, 2), _row(cam, 3)
    lv = ti.Vector([light.dot(right), light.dot(up), -light.dot(fwd)])
    for y, x in vis:
        key = vis[y, x]
        vis[y, x] = ti.i64(EMPTY)
        ray = _ray(cam, x, y)
        c = bg
        z = ti.math.inf
        if key != ti.i64(EMPTY):
            z = _key_depth(key)
            tag = ti.cast((key >> INDEX_BITS) & 3, ti.i32)
            idx = ti.cast(key & ti.i64(MAX_ITEMS - 1), ti.i32)
            if tag == TAG_PARTICLE:
                s = scr[idx]
                nx = (x + 0.5 - s[0]) / s[2]
                ny = (s[1] - (y + 0.5)) / s[2]
                nz = ti.sqrt(ti.max(0.0, 1.0 - nx * nx - ny * ny))
                c = _lambert(scol[idx], ti.Vector([nx, ny, nz]), lv)
            elif tag == TAG_TRIANGLE:
                ia, ib, ic = mt[idx][0], mt[idx][1], mt[idx][2]
                pa, pb, pc = mv[ia], mv[ib], mv[ic]
                p = eye + z * ray
                fn = (pb - pa).cross(pc - pa)
                inv = 1.0 / ti.max(fn.dot(fn), 1e-30)
                wa = (pc - pb).cross(p - pb).dot(fn) * inv
                wb = (pa - pc).cross(p - pc).dot(fn) * inv
                wc = 1.0 - wa - wb
                nrm = wa * mn[ia].normalized(1e-20) + wb * mn[ib].normalized(1e-20) + wc * mn[ic].normalized(1e-20)
                nrm = nrm.normalized(1e-20)
                if nrm.dot(ray) > 0.0:  # two-sided: light the face that looks at the camera
                    nrm = -nrm
                c = _lambert(wa * mc[ia] + wb * mc[ib] + wc * mc[ic], nrm, light)
            else:
                c = lcol[idx]
        if ti.static(ground_on):
            zg = _ground_depth(cam, ray, ground_h)
            if zg < z:
                z = zg
                g = eye + zg * ray
                gc = ground_c
                if ground_checker:
                    odd = (ti.cast(ti.floor(g[0] / ground_tile), ti.i32)
                           + ti.cast(ti.floor(g[2] / ground_tile), ti.i32)) & 1
                    # fade the checker where a pixel covers more than a tile (grazing angles, far away)
                    footprint = zg / cam[0, 3] * ray.norm() / ti.max(ti.abs(ray[1]) / ray.norm(), 1e-6)
                    contrast = ti.math.clamp(1.5 - footprint / ground_tile, 0.0, 1.0)
                    gc = ground_c * (1.0 - 0.15 * contrast * (1.0 if odd else -1.0) - 0.15)
                nrm = vec3(0.0, 1.0 if eye[1] >= ground_h else -1.0, 0.0)
                c = _lambert(gc, nrm, light)
        if ti.static(trans_on):
            t = ti.exp(logt[y, x])
            a = acc[y, x]
            if a[3] > 0.0:
                c = c * t + a.xyz / a[3] * (1.0 - t)
            c += add[y, x]
            acc[y, x] = vec4(0.0)
            add[y, x] = vec3(0.0)
            logt[y, x] = 0.0
        for k in ti.static(range(3)):
            out[y, x, k] = ti.cast(ti.math.clamp(c[k], 0.0, 1.0) * 255.0 + 0.5, ti.u8)
