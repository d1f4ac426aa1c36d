"""GGUI renderer: Taichi's Vulkan scene renderer, offscreen.

Needs a Vulkan driver (on a GPU-less Linux box Debian's ``mesa-vulkan-drivers``
gives the software "lavapipe"/llvmpipe device).  Works with ``ti.init(arch=ti.cpu)``
(checked with taichi 1.7.4); no Vulkan arch is needed.  Creating the window
can crash or hang the process where Vulkan is broken, so check
``probe.vulkan_available()`` (a subprocess test) first, or use ``probe.make_renderer``.

Differences from the software renderer (taichi 1.7.4 GGUI):

- particles are lit point sprites with per-vertex colour and radius
  (``per_vertex_radius`` is used).  GGUI sizes sprites with the image *width*
  where its projection uses the height, so radii are scaled by height / width
  here to match the camera model;
- GGUI has one blend mode (alpha blending, in draw order), so transparent
  particles and streaks are not drawn by GGUI: they are the software
  renderer's transparent layer (``_trans_layer``: soft unlit discs and
  capsules; "additive" adds up, "alpha" is order-independent weighted-average
  compositing), splatted by the same Taichi kernels and added onto GGUI's
  picture.  So "additive" means additive here too, and both renderers draw
  transparent things alike.  Opaque geometry hides them as in the software
  renderer: GGUI's depth buffer is read back (reversed Z:
  d = n (f − z) / (z (f − n))) and each pixel tested against it.  GGUI clears
  a frame once either buffer is read back offscreen, so a frame with opaque
  geometry *and* transparent items draws the opaque geometry twice (depth,
  then colour); without transparent items a frame costs what it did;
- in a shown window (``present``) the picture cannot be read back: there
  transparent particles are GGUI sprites alpha-blended after the opaque
  geometry (additive ones do not add up) and streaks are 2-px lines;
- the ground is a finite checkerboard mesh (64 tiles each way, or ≥ 30 camera
  distances) around the point looked at;
- lighting: ambient + one distant point light placed like the software
  renderer's key light, so colours are close but not identical;
- meshes are sent as three vertices per triangle, oriented here towards the
  side the camera sees (normals flipped and the back colour on back faces),
  because GGUI's own two-sided mode lights |n · l| and has one colour per vertex.
"""

import importlib
import math

import numpy as np
import taichi as ti

from .base import AMBIENT, DIFFUSE, Ground, Renderer, light_world
from .camera import Camera
from .kernels import common as C
from .kernels.transparent import TransparentLayer, compose_over, depth_from_ggui

nd_any1 = ti.types.ndarray(ndim=1)
nd_any2 = ti.types.ndarray(ndim=2)
nd_vbo = ti.types.ndarray(dtype=ti.f32, ndim=2)
nd_idx = ti.types.ndarray(dtype=ti.i32, ndim=1)

# GGUI vertex layout (taichi 1.7.4): 12 f32 per vertex, position 0:3, normal 3:6
# (particles: radius at 3), texture coordinates 6:8, RGBA 8:12.
VBO_STRIDE = 12


@ti.kernel
def _fill_points(n: ti.i32, pos: nd_any2, col: nd_any2, cs: ti.i32, rad: nd_any1, rs: ti.i32,
                 alpha: nd_any1, as_: ti.i32, rscale: ti.f32, vbo: nd_vbo):
    for i in range(n):
        for k in ti.static(range(3)):
            vbo[i, k] = ti.cast(pos[i, k], ti.f32)
            vbo[i, 8 + k] = ti.cast(col[i * cs, k], ti.f32)
        vbo[i, 3] = ti.cast(rad[i * rs], ti.f32) * rscale
        vbo[i, 11] = ti.cast(alpha[i * as_], ti.f32)


@ti.kernel
def _fill_lines(n: ti.i32, a: nd_any2, b: nd_any2, col: nd_any2, cs: ti.i32, vbo: nd_vbo):
    for i in range(n):
        for k in ti.static(range(3)):
            vbo[2 * i, k] = ti.cast(a[i, k], ti.f32)
            vbo[2 * i + 1, k] = ti.cast(b[i, k], ti.f32)
            vbo[2 * i, 8 + k] = ti.cast(col[i * cs, k], ti.f32)
            vbo[2 * i + 1, 8 + k] = ti.cast(col[i * cs, k], ti.f32)
        vbo[2 * i, 11] = 1.0
        vbo[2 * i + 1, 11] = 1.0


@ti.func
def _xyz(a: ti.template(), i):
    return ti.Vector([ti.cast(a[i, 0], ti.f32), ti.cast(a[i, 1], ti.f32), ti.cast(a[i, 2], ti.f32)])


@ti.kernel
def _fill_mesh(nv: ti.i32, nt: ti.i32, verts: nd_any2, col: nd_any2, cs: ti.i32, tris: nd_any2,
               back: nd_any2, bs: ti.i32, has_back: ti.i32, eye: ti.math.vec3, nrm: nd_vbo,
               vbo: nd_vbo, idx: nd_idx):
    """Three vertices per triangle, each side lit like the software renderer.

    Vertex normals are area-weighted, n_v = Σ (x_b − x_a) × (x_c − x_a) over the
    faces at v (in ``nrm``, (V, 3)).  A triangle whose face normal points away from
    the eye shows its back: the vertex normals are flipped and the colour is its
    back colour (``has_back``) or the front's.  GGUI then lights the normals
    given one-sided, max(0, n · l), as the software renderer does; per-triangle
    vertices are what lets a side have its own colour (GGUI has no per-face
    colour or facing test)."""
    for i in range(nv):
        for k in ti.static(range(3)):
            nrm[i, k] = 0.0
    for t in range(nt):
        ia, ib, ic = ti.cast(tris[t, 0], ti.i32), ti.cast(tris[t, 1], ti.i32), ti.cast(tris[t, 2], ti.i32)
        pa, pb, pc = _xyz(verts, ia), _xyz(verts, ib), _xyz(verts, ic)
        fn = (pb - pa).cross(pc - pa)
        for k in ti.static(range(3)):
            nrm[ia, k] += fn[k]  # atomic adds: faces sharing a vertex run in parallel
            nrm[ib, k] += fn[k]
            nrm[ic, k] += fn[k]
    for t in range(nt):
        ia, ib, ic = ti.cast(tris[t, 0], ti.i32), ti.cast(tris[t, 1], ti.i32), ti.cast(tris[t, 2], ti.i32)
        pa = _xyz(verts, ia)
        fn = (_xyz(verts, ib) - pa).cross(_xyz(verts, ic) - pa)
        is_back = fn.dot(pa - eye) > 0.0
        sign = -1.0 if is_back else 1.0
        for j in ti.static(range(3)):
            vi = ti.cast(tris[t, j], ti.i32)
            row = 3 * t + j
            n = sign * ti.Vector([nrm[vi, 0], nrm[vi, 1], nrm[vi, 2]]).normalized(1e-20)
            c = ti.Vector([col[vi * cs, 0], col[vi * cs, 1], col[vi * cs, 2]], ti.f32)
            if is_back and has_back:
                c = ti.Vector([back[t * bs, 0], back[t * bs, 1], back[t * bs, 2]], ti.f32)
            p = _xyz(verts, vi)
            for k in ti.static(range(3)):
                vbo[row, k] = p[k]
                vbo[row, 3 + k] = n[k]
                vbo[row, 8 + k] = c[k]
            vbo[row, 6] = 0.0
            vbo[row, 7] = 0.0
            vbo[row, 11] = 1.0
            idx[row] = row


class _Slot:
    """Vertex (and index) buffers of one draw call, reused across frames, grown by doubling.

    They are our own zero-initialised numpy arrays handed to GGUI's C++ scene
    by pointer: GGUI's Python wrappers (SceneV2) build a fresh, *uninitialised*
    vertex buffer per call, and with garbage in the unused texture-coordinate
    slots meshes were intermittently not drawn at all.  Each draw call of a
    frame needs its own slot because GGUI reads the buffers when it renders.
    """

    def __init__(self, verts_per_item: int, with_indices: bool):
        self.per = verts_per_item
        self.with_indices = with_indices
        self.capacity = 0
        self.vbo = self.idx = self.nrm = None

    def ensure(self, n: int) -> "_Slot":
        if n > self.capacity:
            cap = max(1024, 1 << (n - 1).bit_length())
            self.vbo = np.zeros((cap * self.per, VBO_STRIDE), np.float32)
            if self.with_indices:  # meshes: an index per vertex, and vertex normals (V, 3) as scratch
                self.idx = np.zeros(cap * self.per, np.int32)
                self.nrm = np.zeros((cap, 3), np.float32)
            self.capacity = cap
        return self


def _ground_mesh(g: Ground, camera: Camera):
    """Checkerboard (or flat) quads around the look-at point: vertices (V, 3), tris (T, 3), colours (V, 3)."""
    dist = float(np.linalg.norm(np.subtract(camera.position, camera.lookat)))
    k = int(min(64, max(8, math.ceil(30 * dist / g.tile))))
    cx = math.floor(camera.lookat[0] / g.tile)
    cz = math.floor(camera.lookat[2] / g.tile)
    i, j = np.meshgrid(np.arange(cx - k, cx + k), np.arange(cz - k, cz + k), indexing="ij")
    i, j = i.ravel(), j.ravel()
    corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1]])
    x = (i[:, None] + corners[None, :, 0]) * g.tile
    z = (j[:, None] + corners[None, :, 1]) * g.tile
    verts = np.stack([x, np.full_like(x, g.height, dtype=np.float64), z], axis=-1).reshape(-1, 3)
    base = 4 * np.arange(len(i))[:, None]
    tris = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]]).astype(np.int32)
    shade = np.where((i + j) % 2 == 1, 0.7, 1.0) if g.checker else np.ones(len(i))
    cols = (np.repeat(shade, 4)[:, None] * np.asarray(g.color)[None, :]).astype(np.float32)
    return verts.astype(np.float32), tris, cols


def _field_info(array):
    """GGUI's description of a host numpy buffer (None: "no buffer")."""
    return importlib.import_module("taichi.ui.utils").get_field_info(array)


class GGUIRenderer(Renderer):
    """Renderer on Taichi GGUI's offscreen window (see module docstring for caveats).

    Args:
        width, height: image size [px].
    """

    name = "ggui"

    def __init__(self, width: int, height: int, show_window: bool = False):
        super().__init__(width, height)
        from .. import runtime

        if not runtime.is_initialised():
            raise RuntimeError("call taichi_particles.init() (ti.init) before creating a renderer")
        self._window = ti.ui.Window("taichi_particles", (self.width, self.height), show_window=show_window,
                                    vsync=show_window)
        self._canvas = self._window.get_canvas()
        self._scene = self._window.get_scene()
        self._ti_camera = ti.ui.Camera()
        self._slots: dict[str, list[_Slot]] = {"points": [], "lines": [], "mesh": []}
        self._used: dict[str, int] = {}
        self._ops: list = []  # the frame's GGUI calls, replayable (see _pass)
        self._opaque = False  # the frame has opaque geometry
        self._deferred: list = []  # present(): transparent particles and streaks, drawn last by GGUI
        self._ground_key = None
        self._ground_data = None
        # offscreen: transparent items are the shared transparent layer, composited on GGUI's picture
        self._layer = None if show_window else TransparentLayer(self.height, self.width)
        self._depth = self._vis = self._zbuf = None  # GGUI depth (W, H); opaque depth in the DEPTH/ID layout

    def _slot(self, kind: str, n: int) -> _Slot:
        k = self._used.get(kind, 0)
        self._used[kind] = k + 1
        pool = self._slots[kind]
        if k == len(pool):
            pool.append(_Slot({"lines": 2, "mesh": 3}.get(kind, 1), kind == "mesh"))
        return pool[k].ensure(n)

    def _begin(self, camera: Camera, background: np.ndarray) -> None:
        self._used = {}
        self._ops = [self._setup]
        self._opaque = False
        self._deferred = []
        if self._layer is not None:
            self._layer.begin()
        self._cam = camera
        self._bg = tuple(float(v) for v in background)

    def _setup(self) -> None:
        """Camera, background and lights: the first call of every pass."""
        camera = self._cam
        c = self._ti_camera
        c.position(*camera.position)
        c.lookat(*camera.lookat)
        c.up(*camera.up)
        c.fov(camera.fov)
        c.z_near(camera.near)
        c.z_far(camera.far)
        self._scene.set_camera(c)
        self._canvas.set_background_color(self._bg)
        self._scene.ambient_light((AMBIENT,) * 3)
        dist = float(np.linalg.norm(np.subtract(camera.position, camera.lookat)))
        light_pos = np.asarray(camera.lookat) + light_world(camera) * 1e3 * max(dist, 1.0)
        self._scene.point_light(tuple(float(v) for v in light_pos), (DIFFUSE,) * 3)

    def _draw_particles(self, pos, col, rad, blend, alpha) -> None:
        if blend == "opaque":
            self._opaque = True
            self._points(pos, col, rad, np.ones(1, np.float32))
        elif self._layer is not None:
            self._layer.add_discs(pos, col, rad, blend, alpha)
        else:  # a shown window: GGUI sprites, alpha-blended after the opaque geometry
            self._deferred.append(("points", pos, col, rad, alpha))

    def _draw_streaks(self, a, b, col, rad, blend, alpha) -> None:
        if self._layer is not None:
            self._layer.add_streaks(a, b, col, rad, blend, alpha)
        else:
            self._deferred.append(("lines", a, b, col, 2))

    def _points(self, pos, col, rad, alpha) -> None:
        n = len(pos)
        sl = self._slot("points", n)
        _fill_points(n, pos, col, int(len(col) > 1), rad, int(len(rad) > 1), alpha, int(len(alpha) > 1),
                     self.height / self.width, sl.vbo)
        info, mean = _field_info(sl.vbo), float(rad.mean())
        self._ops.append(lambda: self._scene.scene.particles(info, True, True, (0.5, 0.5, 0.5), mean, n, 0))

    def _draw_lines(self, a, b, col, width_px) -> None:
        n = len(a)
        sl = self._slot("lines", n)
        _fill_lines(n, a, b, col, int(len(col) > 1), sl.vbo)
        self._opaque = True
        info, none, width = _field_info(sl.vbo), _field_info(None), float(width_px)
        self._ops.append(lambda: self._scene.scene.lines(info, none, True, (0.5, 0.5, 0.5), width,
                                                         2 * n, 0, 2 * n, 0))

    def _draw_mesh(self, vertices, triangles, col, back) -> None:
        nv, nt = len(vertices), len(triangles)
        sl = self._slot("mesh", max(nv, nt))
        has_back = back is not None
        back, bs = (back, int(len(back) > 1)) if has_back else (col, 0)  # placeholder, not read
        eye = ti.Vector([float(c) for c in self.camera.position])
        _fill_mesh(nv, nt, vertices, col, int(len(col) > 1), triangles, back, bs, int(has_back), eye, sl.nrm,
                   sl.vbo, sl.idx)
        # indexed (0, 1, 2, ...) like every mesh here: GGUI keeps a pooled renderable indexed once it was
        # given indices; one-sided lighting of the normals oriented above (two_sided would light |n · l|)
        self._opaque = True
        info, idx = _field_info(sl.vbo), _field_info(sl.idx)
        self._ops.append(lambda: self._scene.scene.mesh(info, True, idx, (0.5, 0.5, 0.5), False,
                                                        3 * nt, 0, 3 * nt, 0, False))

    def _draw_ground(self, ground: Ground) -> None:
        cam = self.camera
        key = (ground, cam.lookat, cam.position)
        if key != self._ground_key:
            self._ground_data = _ground_mesh(ground, cam)
            self._ground_key = key
        v, t, c = self._ground_data
        self._draw_mesh(v, t, c, None)

    @property
    def window(self):
        """The ti.ui.Window (for a visible window: its GUI, events and cursor)."""
        return self._window

    def _pass(self) -> None:
        """Hand the frame's calls to GGUI (GGUI forgets them when a frame is read back offscreen)."""
        for op in self._ops:
            op()
        self._canvas.scene(self._scene)

    def _flush(self) -> None:
        for kind, *args in self._deferred:
            (self._points if kind == "points" else self._draw_lines)(*args)
        self._deferred = []
        self._pass()

    def present(self) -> None:
        """Finish the frame on screen (a window made with show_window=True) instead of reading it back."""
        self._check_frame("present")
        self._in_frame = False
        self._flush()
        self._window.show()

    def _end(self) -> np.ndarray:
        layer = self._layer
        if layer is None or not layer.count:
            self._flush()
            return to_rgb8(self._window.get_image_buffer_as_numpy(), self.width, self.height)
        if self._depth is None:
            h, w = self.height, self.width
            self._depth = ti.field(ti.f32, shape=(w, h))
            self._vis, self._zbuf = ti.field(ti.i32, shape=(h, w)), ti.field(ti.f32, shape=(h, w))
        if self._opaque:  # pass 1: the opaque geometry's depth
            self._pass()
            self._window.get_depth_buffer(self._depth)
            depth_from_ggui(self._depth, self._cam.near, self._cam.far, self._vis, self._zbuf)
        else:
            C.clear_vis(C.ID, self._vis, self._zbuf)
        self._pass()  # pass 2 (or the only one): the opaque picture
        image = np.asarray(self._window.get_image_buffer_as_numpy())
        if image.shape[:2] != (self.width, self.height):
            raise RuntimeError(f"unexpected GGUI image buffer shape {image.shape} for a "
                               f"{self.width}x{self.height} window")
        if image.dtype == np.uint8:
            image = image.astype(np.float32) / 255.0
        fields = layer.splat(C.ID, self._vis, self._zbuf, self._kernel_cam(), 0, 0.0)
        out = np.empty((self.height, self.width, 3), np.uint8)
        compose_over(np.ascontiguousarray(image, np.float32), out, *fields)
        layer.composed()
        return out

    def _kernel_cam(self):
        return ti.Matrix(self._cam.kernel_params(self.width, self.height).tolist())

    def close(self) -> None:
        if self._window is not None:
            self._window.destroy()
            self._window = None


def to_rgb8(buf: np.ndarray, width: int, height: int) -> np.ndarray:
    """GGUI image buffer (width, height, 4) float in [0, 1], row 0 at the *bottom*
    → (height, width, 3) uint8 with row 0 at the top."""
    buf = np.asarray(buf)
    if buf.shape[:2] != (width, height):
        raise RuntimeError(f"unexpected GGUI image buffer shape {buf.shape} for a {width}x{height} window")
    rgb = buf[:, :, :3].transpose(1, 0, 2)[::-1]
    if rgb.dtype == np.uint8:
        return np.ascontiguousarray(rgb)
    return (np.clip(rgb, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
