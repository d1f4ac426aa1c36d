"""Shared pieces of the software renderer's kernels: camera maths and the visibility buffer.

Opaque geometry resolves visibility per pixel in one of two ways (chosen per
renderer, passed to kernels as the compile-time ``vmode``):

- ``PACKED`` (CPU, CUDA, AMDGPU: archs with 64-bit atomics): one int64 per
  pixel, ``atomic_min`` of ``(depth bits << 32) | (tag << 29) | index``.
  Positive float32 depths order like their bit patterns, so one pass leaves the
  nearest primitive, ties broken by index.
- ``DEPTH`` then ``ID`` (every other arch, e.g. Vulkan, Metal): all opaque
  primitives are rasterised twice, first a float ``atomic_min`` of the depth
  into ``zbuf`` (f32), then a plain store of ``(tag << 29) | index`` into
  ``vis`` (i32) where the primitive's depth equals the stored one within
  ``ID_ULPS`` units in the last place (so different rounding in the two
  kernels cannot punch holes).  Only primitives at equal depth race, and then
  either may win.  Integer atomics are avoided on purpose: inside serial loops
  they miscompiled on Vulkan (taichi 1.7.4, Mesa lavapipe 22.3: loops ran too
  few iterations) while float atomics worked.

Camera parameters travel as a (4, 4) f32 matrix (see ``Camera.kernel_params``):
rows right, up, forward, eye; last column focal length [px], centre x, centre y
[px], near [m].  A moving camera never recompiles anything.
"""
import taichi as ti

PACKED, DEPTH, ID = 0, 1, 2
EMPTY64 = (1 << 63) - 1  # key of a pixel without opaque geometry (PACKED)
EMPTY32 = (1 << 31) - 1  # same for vis (DEPTH, ID); zbuf starts at +inf
TAG_PARTICLE, TAG_TRIANGLE, TAG_LINE = 0, 1, 2
INDEX_BITS = 29  # 2 tag bits + 29 index bits stay positive in an int32
MAX_ITEMS = 1 << INDEX_BITS
ID_ULPS = 8
from ..base import AMBIENT, DIFFUSE  # noqa: E402,F401  (one lighting model for both renderers)

MIN_SPLAT_PX = 0.7072  # a disc this big always covers the pixel holding its centre

vec3 = ti.math.vec3
vec4 = ti.math.vec4
cam_t = ti.types.matrix(4, 4, ti.f32)
nd_vec3 = ti.types.ndarray(dtype=vec3, ndim=1)
nd_vec4 = ti.types.ndarray(dtype=vec4, ndim=1)
nd_f32 = ti.types.ndarray(dtype=ti.f32, ndim=1)
nd_i32 = ti.types.ndarray(dtype=ti.i32, ndim=1)
nd_ivec2 = ti.types.ndarray(dtype=ti.math.ivec2, ndim=1)
nd_ivec3 = ti.types.ndarray(dtype=ti.math.ivec3, ndim=1)
nd_any1 = ti.types.ndarray(ndim=1)
nd_any2 = ti.types.ndarray(ndim=2)


@ti.func
def rgb_row(col: ti.template(), i, stride):
    """Row i·stride of an (N, 3) colour array as an f32 colour (stride 0: one colour for all)."""
    return ti.Vector([col[i * stride, 0], col[i * stride, 1], col[i * stride, 2]], ti.f32)


@ti.func
def xyz_row(a: ti.template(), i):
    """Row i of an (N, 3) array as an f32 3-vector."""
    return ti.Vector([a[i, 0], a[i, 1], a[i, 2]], ti.f32)


@ti.func
def over_layer(c, acc: ti.template(), add: ti.template(), logt: ti.template(), y, x):
    """Colour c seen through pixel (y, x) of the transparent layer, c T + (acc.rgb / acc.w)(1 − T) + add
    with T = exp(logt); clears that pixel of the layer."""
    t = ti.exp(logt[y, x])
    a = acc[y, x]
    if a[3] > 0.0:
        c = c * t + a.xyz / a[3] * (1.0 - t)
    c += add[y, x]
    acc[y, x] = vec4(0.0)
    add[y, x] = vec3(0.0)
    logt[y, x] = 0.0
    return c


@ti.func
def row(cam: ti.template(), r: ti.template()):
    return ti.Vector([cam[r, 0], cam[r, 1], cam[r, 2]])


@ti.func
def to_view(cam, p):
    """World point -> (x_view, y_view, depth), depth along the forward axis."""
    v = p - row(cam, 3)
    return ti.Vector([v.dot(row(cam, 0)), v.dot(row(cam, 1)), v.dot(row(cam, 2))])


@ti.func
def to_screen(cam, v):
    """View coordinates -> (pixel x, pixel y (down), depth); needs depth > 0."""
    f = cam[0, 3]
    return ti.Vector([cam[1, 3] + v[0] / v[2] * f, cam[2, 3] - v[1] / v[2] * f, v[2]])


@ti.func
def pixel_ray(cam, x, y):
    """Direction through pixel (x, y), scaled so its forward component is 1:
    the point at view depth z on it is eye + z * ray."""
    f = cam[0, 3]
    return row(cam, 2) + (x + 0.5 - cam[1, 3]) / f * row(cam, 0) + (cam[2, 3] - (y + 0.5)) / f * row(cam, 1)


@ti.func
def pixel_span(lo, hi, n):
    """Pixel indices [i0, i1] whose centres may lie in [lo, hi], clamped to [0, n - 1]."""
    return ti.max(0, ti.cast(ti.floor(lo), ti.i32)), ti.min(n - 1, ti.cast(ti.floor(hi), ti.i32))


@ti.func
def centre_span(c, half, n):
    """Pixel indices [i0, i1] (clamped to [0, n - 1]) whose centres i + 0.5 lie in [c - half, c + half]."""
    return (ti.max(0, ti.cast(ti.ceil(c - half - 0.5), ti.i32)),
            ti.min(n - 1, ti.cast(ti.floor(c + half - 0.5), ti.i32)))


@ti.func
def ground_depth(cam, ray, height):
    """View depth where the pixel ray meets the plane y = height, or +inf."""
    z = ti.math.inf
    if ti.abs(ray[1]) > 1e-12:
        t = (height - cam[3, 1]) / ray[1]
        if t > cam[3, 3]:
            z = t
    return z


@ti.func
def depth_bits(z):
    return ti.bit_cast(ti.cast(z, ti.f32), ti.i32)


@ti.func
def packed_key(z, tag, index):
    """The PACKED visibility key (depth bits << 32) | (tag << INDEX_BITS) | index."""
    return (ti.cast(depth_bits(z), ti.i64) << 32) | ti.cast((tag << INDEX_BITS) | index, ti.i64)


@ti.func
def vis_write_owned(vis: ti.template(), y, x, z, tag, index):
    """``vis_write`` (PACKED) of a sample no other thread writes meanwhile: a plain store keeps the minimum."""
    key = packed_key(z, tag, index)
    if key < vis[y, x]:
        vis[y, x] = key


@ti.func
def vis_write(vmode: ti.template(), vis: ti.template(), zbuf: ti.template(), y, x, z, tag, index):
    """Offer a primitive's pixel at view depth z to the visibility buffer."""
    if ti.static(vmode == PACKED):
        key = packed_key(z, tag, index)
        if key < vis[y, x]:  # plain read first: most covered pixels lose, skip the atomic
            ti.atomic_min(vis[y, x], key)
    elif ti.static(vmode == DEPTH):
        zf = ti.cast(z, ti.f32)
        if zf < zbuf[y, x]:
            ti.atomic_min(zbuf[y, x], zf)
    else:
        if ti.abs(depth_bits(z) - depth_bits(zbuf[y, x])) <= ID_ULPS:
            vis[y, x] = (tag << INDEX_BITS) | index


@ti.func
def vis_may_win(vmode: ti.template(), vis: ti.template(), zbuf: ti.template(), y, x, z_lo, tag, index):
    """Whether a primitive none of whose pixels is nearer than z_lo could still win pixel (y, x):
    a cheap test before computing its exact depth there (always 1 in the ID pass, which needs it)."""
    win = 1
    if ti.static(vmode == PACKED):
        win = ti.cast(packed_key(z_lo, tag, index) < vis[y, x], ti.i32)
    elif ti.static(vmode == DEPTH):
        win = ti.cast(ti.cast(z_lo, ti.f32) < zbuf[y, x], ti.i32)
    return win


@ti.func
def vis_read(vmode: ti.template(), vis: ti.template(), zbuf: ti.template(), y, x):
    """-> (hit 0/1, depth, tag, index) of the nearest opaque primitive at pixel (y, x)."""
    hit = 0
    z = ti.math.inf
    item = 0
    if ti.static(vmode == PACKED):
        key = vis[y, x]
        if key != ti.i64(EMPTY64):
            hit = 1
            z = ti.bit_cast(ti.cast(key >> 32, ti.i32), ti.f32)
            item = ti.cast(key & ti.i64(0xFFFFFFFF), ti.i32)
    else:
        item = vis[y, x]
        if item != EMPTY32:
            hit = 1
            z = zbuf[y, x]
    return hit, z, item >> INDEX_BITS, item & (MAX_ITEMS - 1)


@ti.func
def vis_reset(vmode: ti.template(), vis: ti.template(), zbuf: ti.template(), y, x):
    if ti.static(vmode == PACKED):
        vis[y, x] = ti.i64(EMPTY64)
    else:
        vis[y, x] = EMPTY32
        zbuf[y, x] = ti.math.inf


@ti.kernel
def clear_vis(vmode: ti.template(), vis: ti.template(), zbuf: ti.template()):
    for y, x in vis:
        vis_reset(vmode, vis, zbuf, y, x)


class Buffers:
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
        if need > MAX_ITEMS:
            raise ValueError(f"too many primitives in one frame ({need} > {MAX_ITEMS})")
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
