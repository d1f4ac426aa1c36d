"""Rasterising kernels of the software renderer: one parallel loop over primitives, each
covering its own screen bounding box and offering pixels to the visibility buffer
(see ``_soft_common``).  Sources are numpy arrays or ti.ndarrays of any float
dtype; a per-item attribute given once uses stride 0.
"""
import taichi as ti

from .bands import BAND_ROWS
from .common import (
    MIN_SPLAT_PX,
    PACKED,
    TAG_LINE,
    TAG_PARTICLE,
    TAG_TRIANGLE,
    cam_t,
    centre_span,
    nd_any1,
    nd_any2,
    nd_f32,
    nd_i32,
    nd_ivec2,
    nd_ivec3,
    nd_vec3,
    nd_vec4,
    pixel_span,
    rgb_row,
    to_screen,
    to_view,
    vec3,
    vis_may_win,
    vis_write,
    vis_write_owned,
    xyz_row,
)


@ti.kernel
def append_rows(n: ti.i32, offset: ti.i32, src: nd_any2, stride: ti.i32, dst: nd_any2):
    """dst[offset + i, :] = src[i * stride, :] for i < n (queues deferred primitives)."""
    for i in range(n):
        for k in range(dst.shape[1]):
            dst[offset + i, k] = ti.cast(src[i * stride, k], ti.f32)


@ti.kernel
def append_values(n: ti.i32, offset: ti.i32, src: nd_any1, stride: ti.i32, dst: nd_f32):
    for i in range(n):
        dst[offset + i] = ti.cast(src[i * stride], ti.f32)


@ti.func
def _project(cam, i, offset, pos: ti.template(), col: ti.template(), col_stride, rad: ti.template(), rad_stride,
             scr: ti.template(), scol: ti.template()):
    """Store the colour of ball offset + i and its screen data s = (screen x, y, radius ρ [px],
    depth z_c [m]) for the splat and the shading ((0, 0, 1, −1) when it is not drawn: behind the
    near plane, or r ≤ 0); returns (drawn 0/1, s, r [m])."""
    p = xyz_row(pos, i)
    r = ti.cast(rad[i * rad_stride], ti.f32)
    scol[offset + i] = rgb_row(col, i, col_stride)
    v = to_view(cam, p)
    s = ti.Vector([0.0, 0.0, 1.0, -1.0])
    drawn = 0
    if v[2] > cam[3, 3] and r > 0.0:
        c = to_screen(cam, v)
        s = ti.Vector([c[0], c[1], ti.max(r / v[2] * cam[0, 3], MIN_SPLAT_PX), v[2]])
        drawn = 1
    scr[offset + i] = s
    return drawn, s, r


@ti.kernel
def project_balls(cam: cam_t, n: ti.i32, offset: ti.i32, pos: nd_any2, col: nd_any2, col_stride: ti.i32,
                  rad: nd_any1, rad_stride: ti.i32, scr: nd_vec4, scol: nd_vec3, h: ti.i32, spans: nd_ivec2):
    """Project balls offset .. offset + n − 1 (:func:`_project`) and store the sample rows each
    covers, spans[i] = (first, last) of h rows ((0, −1) when not drawn), for the band lists."""
    for i in range(n):
        drawn, s, _ = _project(cam, i, offset, pos, col, col_stride, rad, rad_stride, scr, scol)
        y0, y1 = centre_span(s[1], s[2], h)
        spans[i] = ti.Vector([y0, y1]) if drawn else ti.Vector([0, -1])


@ti.kernel
def splat_bands(vis: ti.template(), cam: cam_t, offset: ti.i32, rad: nd_any1, rad_stride: ti.i32, scr: nd_vec4,
                start: ti.template(), items: nd_i32):
    """The banded opaque splat (CPU, PACKED; ``_soft_bands``): each band's balls (offset + k,
    projected by :func:`project_balls`) offer the samples of the band's rows with plain stores;
    the same keys as :func:`splat_opaque`'s (a minimum does not depend on the order)."""
    w, h = vis.shape[1], vis.shape[0]
    ti.loop_config(block_dim=1)  # a band per task: their loads differ a lot
    for b in range(start.shape[0] - 1):
        for j in range(start[b], start[b + 1]):
            k = items[j]
            s = scr[offset + k]
            y0, y1 = centre_span(s[1], s[2], h)
            for y in range(ti.max(y0, b * BAND_ROWS), ti.min(y1, b * BAND_ROWS + BAND_ROWS - 1) + 1):
                splat_row(PACKED, vis, vis, cam[3, 3], s, ti.cast(rad[k * rad_stride], ti.f32), y, w, offset + k, True)


@ti.kernel
def splat_opaque(vmode: ti.template(), vis: ti.template(), zbuf: ti.template(), cam: cam_t, n: ti.i32,
                 offset: ti.i32, pos: nd_any2, col: nd_any2, col_stride: ti.i32, rad: nd_any1, rad_stride: ti.i32,
                 scr: nd_vec4, scol: nd_vec3):
    """Splat n lit spheres with per-pixel sphere depth, as balls offset .. offset + n − 1; stores
    their screen data and colours for shading (:func:`_project`), and offers their samples to the
    visibility buffer (:func:`splat_row`)."""
    w, h = vis.shape[1], vis.shape[0]
    for i in range(n):
        drawn, s, r = _project(cam, i, offset, pos, col, col_stride, rad, rad_stride, scr, scol)
        if drawn:
            y0, y1 = centre_span(s[1], s[2], h)
            for y in range(y0, y1 + 1):
                splat_row(vmode, vis, zbuf, cam[3, 3], s, r, y, w, offset + i, False)


@ti.func
def splat_row(vmode: ti.template(), vis: ti.template(), zbuf: ti.template(), near, s, r, y, w, index,
              owned: ti.template()):
    """Offer row y's samples inside the disc of ball ``index`` (s = (x, y, ρ [px], z_c [m]), radius
    r [m]) to the visibility buffer, w samples wide. A sample already held by something nearer than
    the sphere's front, z_front = max(z_c − r, near), is skipped before the sphere's depth there,
    z = max(z_c − r·sqrt(1 − d²/ρ²), near) ≥ z_front, is computed. ``owned``: the row is this
    thread's alone (``_soft_bands``), so a plain store replaces the atomic minimum."""
    rc = s[2]
    inv = 1.0 / (rc * rc)
    z_front = ti.max(s[3] - r, near)
    dy = y + 0.5 - s[1]
    x0, x1 = centre_span(s[0], ti.sqrt(ti.max(rc * rc - dy * dy, 0.0)), w)
    for x in range(x0, x1 + 1):
        if vis_may_win(vmode, vis, zbuf, y, x, z_front, TAG_PARTICLE, index):
            dx = x + 0.5 - s[0]
            d2 = (dx * dx + dy * dy) * inv
            z = ti.max(s[3] - r * ti.sqrt(ti.max(1.0 - d2, 0.0)), near)
            if ti.static(owned):
                vis_write_owned(vis, y, x, z, TAG_PARTICLE, index)
            else:
                vis_write(vmode, vis, zbuf, y, x, z, TAG_PARTICLE, index)


@ti.kernel
def append_mesh(nv: ti.i32, voff: ti.i32, nt: ti.i32, toff: ti.i32,
                verts: nd_any2, col: nd_any2, col_stride: ti.i32, tris: nd_any2,
                back: nd_any2, back_stride: ti.i32, has_back: ti.i32,
                mv: nd_vec3, mn: nd_vec3, mc: nd_vec3, mt: nd_ivec3, mb: nd_vec3):
    """Copy a mesh into the frame's mesh buffers and accumulate area-weighted vertex normals
    n_v = Σ (x_b − x_a) × (x_c − x_a) over the faces at v (normalised when shading).

    mb holds each triangle's back colour, or (−1, −1, −1) without one (``has_back`` 0):
    the back then shows the front's colours."""
    for i in range(nv):
        mv[voff + i] = xyz_row(verts, i)
        mc[voff + i] = rgb_row(col, i, col_stride)
        mn[voff + i] = vec3(0.0)
    for t in range(nt):
        mt[toff + t] = ti.Vector([tris[t, 0], tris[t, 1], tris[t, 2]], ti.i32) + voff
        mb[toff + t] = vec3(-1.0)
        if has_back:
            mb[toff + t] = rgb_row(back, t, back_stride)
    for t in range(nt):
        ia, ib, ic = mt[toff + t][0], mt[toff + t][1], mt[toff + t][2]
        fn = (mv[ib] - mv[ia]).cross(mv[ic] - mv[ia])
        mn[ia] += fn  # atomic adds: faces sharing a vertex run in parallel
        mn[ib] += fn
        mn[ic] += fn


@ti.func
def _edge(p, q, px, py):
    """Edge function of the directed edge p -> q at pixel centre (px, py): twice the signed
    area of (p, q, centre), > 0 where the centre lies to the left of p -> q."""
    return (p[0] - px) * (q[1] - py) - (p[1] - py) * (q[0] - px)


@ti.func
def _shared_edge(i, j, pi, pj, px, py):
    """Edge function of i -> j, evaluated from the lower vertex index to the higher one and
    negated if needed, so the two triangles sharing an edge get exactly opposite values
    (bit for bit, whatever the compiler contracts): no pixel centre on it is missed by both."""
    e = 0.0
    if i < j:
        e = _edge(pi, pj, px, py)
    else:
        e = -_edge(pj, pi, px, py)
    return e


@ti.kernel
def raster_triangles(vmode: ti.template(), vis: ti.template(), zbuf: ti.template(), cam: cam_t, nt: ti.i32,
                     toff: ti.i32, mv: nd_vec3, mt: nd_ivec3):
    """Rasterise triangles toff .. toff + nt - 1 (screen-space edge functions, watertight on
    shared edges; 1/z depth interpolation).  Triangles with a vertex nearer than the near
    distance are skipped."""
    w, h = vis.shape[1], vis.shape[0]
    near = cam[3, 3]
    for k in range(nt):
        t = toff + k
        ia, ib, ic = mt[t][0], mt[t][1], mt[t][2]
        a = to_view(cam, mv[ia])
        b = to_view(cam, mv[ib])
        c = to_view(cam, mv[ic])
        if a[2] > near and b[2] > near and c[2] > near:
            pa, pb, pc = to_screen(cam, a), to_screen(cam, b), to_screen(cam, c)
            area = (pb[0] - pa[0]) * (pc[1] - pa[1]) - (pb[1] - pa[1]) * (pc[0] - pa[0])
            if ti.abs(area) > 1e-12:
                x0, x1 = pixel_span(ti.min(pa[0], pb[0], pc[0]), ti.max(pa[0], pb[0], pc[0]), w)
                y0, y1 = pixel_span(ti.min(pa[1], pb[1], pc[1]), ti.max(pa[1], pb[1], pc[1]), h)
                orient = 1.0 if area > 0.0 else -1.0
                for y in range(y0, y1 + 1):
                    py = y + 0.5
                    for x in range(x0, x1 + 1):
                        px = x + 0.5
                        # barycentric weights up to the common factor 1 / area: wa from edge b -> c, ...
                        ea = orient * _shared_edge(ib, ic, pb, pc, px, py)
                        eb = orient * _shared_edge(ic, ia, pc, pa, px, py)
                        ec = orient * _shared_edge(ia, ib, pa, pb, px, py)
                        total = ea + eb + ec
                        if ea >= 0.0 and eb >= 0.0 and ec >= 0.0 and total > 0.0:
                            z = total / (ea / pa[2] + eb / pb[2] + ec / pc[2])
                            vis_write(vmode, vis, zbuf, y, x, z, TAG_TRIANGLE, t)


@ti.kernel
def raster_lines(vmode: ti.template(), vis: ti.template(), zbuf: ti.template(), cam: cam_t, n: ti.i32,
                 offset: ti.i32, pa: nd_any2, pb: nd_any2, col: nd_any2, col_stride: ti.i32,
                 width: nd_any1, width_stride: ti.i32, lcol: nd_vec3):
    """Rasterise segments (DDA along the major axis, ``width`` pixels across it), clipped to
    the near plane and to the screen; depth interpolated as 1/z."""
    w, h = vis.shape[1], vis.shape[0]
    near = cam[3, 3]
    for i in range(n):
        lcol[offset + i] = rgb_row(col, i, col_stride)
        lw = ti.cast(width[i * width_stride], ti.i32)
        a = to_view(cam, xyz_row(pa, i))
        b = to_view(cam, xyz_row(pb, i))
        if a[2] > near or b[2] > near:
            if a[2] < near:
                a = b + (a - b) * ((b[2] - near) / (b[2] - a[2]))
            if b[2] < near:
                b = a + (b - a) * ((a[2] - near) / (a[2] - b[2]))
            sa, sb = to_screen(cam, a), to_screen(cam, b)
            d = sb - sa
            d[2] = 1.0 / sb[2] - 1.0 / sa[2]  # 1/z is affine in screen space
            # Liang-Barsky clip of sa + t d, t in [0, 1], to the screen padded by the width
            t0, t1 = 0.0, 1.0
            pad = ti.cast(lw, ti.f32)
            for axis in ti.static(range(2)):
                lo, hi = -pad, ti.cast(w if axis == 0 else h, ti.f32) + pad
                if ti.abs(d[axis]) < 1e-12:
                    if sa[axis] < lo or sa[axis] > hi:
                        t0 = 2.0
                else:
                    ta = (lo - sa[axis]) / d[axis]
                    tb = (hi - sa[axis]) / d[axis]
                    t0 = ti.max(t0, ti.min(ta, tb))
                    t1 = ti.min(t1, ti.max(ta, tb))
            if t0 <= t1:
                ex = (t1 - t0) * ti.abs(d[0])
                ey = (t1 - t0) * ti.abs(d[1])
                major = 0 if ex >= ey else 1
                steps = ti.cast(ti.ceil(ti.max(ex, ey)), ti.i32) + 1
                for s in range(steps):
                    u = t0 + (t1 - t0) * (s / ti.max(steps - 1, 1))
                    px = sa[0] + u * d[0]
                    py = sa[1] + u * d[1]
                    z = 1.0 / (1.0 / sa[2] + u * d[2])
                    for k in range(lw):
                        o = k - 0.5 * (lw - 1)
                        x = ti.cast(ti.floor(px + (o if major == 1 else 0.0)), ti.i32)
                        y = ti.cast(ti.floor(py + (o if major == 0 else 0.0)), ti.i32)
                        if 0 <= x < w and 0 <= y < h:
                            vis_write(vmode, vis, zbuf, y, x, z, TAG_LINE, offset + i)
