"""Perspective camera: view/projection math shared by every renderer.

Conventions (both renderers follow them):

- world: metres, right-handed, +y is up;
- view space: OpenGL style, the camera looks down -z; "depth" below means the
  positive distance along the viewing direction, ``z_view = dot(p - eye, forward)``;
- pixels: x to the right, y downwards, row 0 is the top of the picture; pixel
  ``(row i, column j)`` covers ``[j, j+1) x [i, i+1)`` and its centre is
  ``(j + 0.5, i + 0.5)``;
- ``fov`` is the *vertical* field of view in degrees; the horizontal one follows
  from the aspect ratio width / height.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def _unit(v: np.ndarray, name: str) -> np.ndarray:
    n = float(np.linalg.norm(v))
    if not math.isfinite(n) or n < 1e-12:
        raise ValueError(f"camera {name} is degenerate: {v}")
    return v / n


@dataclass
class Camera:
    """A pinhole camera.

    Attributes:
        position: eye position [m], (3,).
        lookat: point looked at [m], (3,).
        up: approximate up direction, (3,); re-orthogonalised against the view direction.
        fov: vertical field of view [degrees].
        near: near clipping distance [m] (geometry closer than this is not drawn).
        far: far distance [m], only used by :meth:`projection_matrix`.
    """

    position: tuple = (0.0, 0.0, 3.0)
    lookat: tuple = (0.0, 0.0, 0.0)
    up: tuple = (0.0, 1.0, 0.0)
    fov: float = 45.0
    near: float = 0.01
    far: float = 1000.0

    def __post_init__(self):
        self.position = tuple(float(c) for c in self.position)
        self.lookat = tuple(float(c) for c in self.lookat)
        self.up = tuple(float(c) for c in self.up)
        if not 0.0 < self.fov < 180.0:
            raise ValueError(f"camera fov must be in (0, 180) degrees, got {self.fov}")
        if not 0.0 < self.near < self.far:
            raise ValueError(f"camera needs 0 < near < far, got near={self.near}, far={self.far}")

    # --- frame -------------------------------------------------------------
    def basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Orthonormal camera frame ``(right, up, forward)``, each (3,), in world coordinates."""
        eye = np.asarray(self.position, np.float64)
        forward = _unit(np.asarray(self.lookat, np.float64) - eye, "view direction (lookat - position)")
        right = _unit(np.cross(forward, np.asarray(self.up, np.float64)), "up (parallel to the view direction)")
        up = np.cross(right, forward)
        return right, up, forward

    def focal_px(self, height: int) -> float:
        """Focal length in pixels for an image ``height`` pixels tall: (H/2) / tan(fov/2)."""
        return 0.5 * height / math.tan(math.radians(self.fov) * 0.5)

    # --- matrices (OpenGL conventions) -----------------------------------
    def view_matrix(self) -> np.ndarray:
        """World → view transform, (4, 4); the camera looks down -z in view space."""
        right, up, forward = self.basis()
        eye = np.asarray(self.position, np.float64)
        m = np.eye(4)
        m[0, :3], m[1, :3], m[2, :3] = right, up, -forward
        m[:3, 3] = -m[:3, :3] @ eye
        return m

    def projection_matrix(self, aspect: float) -> np.ndarray:
        """View → clip transform, (4, 4), OpenGL style (NDC z in [-1, 1]); aspect = width / height."""
        f = 1.0 / math.tan(math.radians(self.fov) * 0.5)
        n, fa = self.near, self.far
        m = np.zeros((4, 4))
        m[0, 0] = f / aspect
        m[1, 1] = f
        m[2, 2] = (fa + n) / (n - fa)
        m[2, 3] = 2.0 * fa * n / (n - fa)
        m[3, 2] = -1.0
        return m

    # --- projection ------------------------------------------------------
    def project(self, points, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
        """Project world points to pixel coordinates.

        Args:
            points: positions [m], (N, 3) or (3,).
            width, height: image size [px].

        Returns:
            ``(xy, depth)``: pixel coordinates (N, 2) as (x right, y down) with
            row 0 at the top, and view depth [m] (N,) (≤ 0 means behind the eye).
        """
        p = np.atleast_2d(np.asarray(points, np.float64)) - np.asarray(self.position)
        right, up, forward = self.basis()
        z = p @ forward
        f = self.focal_px(height)
        with np.errstate(divide="ignore", invalid="ignore"):
            x = 0.5 * width + (p @ right) / z * f
            y = 0.5 * height - (p @ up) / z * f
        return np.stack([x, y], axis=1), z

    def pixel_radius(self, radii, depth, height: int) -> np.ndarray:
        """Screen radius [px] of spheres of radius ``radii`` [m] at view ``depth`` [m]."""
        return np.asarray(radii, np.float64) / np.asarray(depth, np.float64) * self.focal_px(height)

    def kernel_params(self, width: int, height: int) -> np.ndarray:
        """Packed (4, 4) float32 matrix handed to the software kernels.

        Rows are right, up, forward, eye; the last column holds focal length
        [px], image centre x, image centre y [px] and the near distance [m].
        """
        right, up, forward = self.basis()
        m = np.zeros((4, 4), np.float32)
        m[0, :3], m[1, :3], m[2, :3] = right, up, forward
        m[3, :3] = self.position
        m[:, 3] = (self.focal_px(height), 0.5 * width, 0.5 * height, self.near)
        return m


def auto_frame(positions, aspect: float = 16 / 9, fov: float = 45.0, margin: float = 1.1,
               azimuth: float = 25.0, elevation: float = 20.0, centre=None) -> Camera:
    """A camera that frames a point cloud.

    It looks at the centre of the axis-aligned bounding box from the front (+z)
    and slightly above (``elevation`` degrees) and to the right (``azimuth``
    degrees), far enough that all eight box corners fit in the picture with
    ``margin`` (1.1 = 10 % border).

    Args:
        positions: point positions [m], (N, 3); non-finite rows are ignored.
        aspect: image width / height.
        fov: vertical field of view [degrees].
        centre: point looked at [m], (3,); default the box's centre (any centre works:
            the distance is chosen so that every corner still fits).
    """
    p = np.asarray(positions, np.float64).reshape(-1, 3)
    p = p[np.isfinite(p).all(axis=1)]
    if len(p) == 0:
        lo, hi = np.array([-1.0, -1.0, -1.0]), np.array([1.0, 1.0, 1.0])
    else:
        lo, hi = p.min(axis=0), p.max(axis=0)
    mid = 0.5 * (lo + hi)
    centre = mid if centre is None else np.asarray(centre, np.float64)
    half = 0.5 * (hi - lo)
    size = float(half.max())
    # a flat or single-point cloud still gets a finite, sensible box
    half = np.maximum(half, max(1e-2 * size, 1e-3) if size > 0 else 0.5)

    az, el = math.radians(azimuth), math.radians(elevation)
    back = np.array([math.cos(el) * math.sin(az), math.sin(el), math.cos(el) * math.cos(az)])
    probe = Camera(position=tuple(back), lookat=(0.0, 0.0, 0.0), fov=fov)  # the basis needs only the direction
    right, up, _ = probe.basis()

    tan_v = math.tan(math.radians(fov) * 0.5) / margin
    tan_h = tan_v * aspect
    corners = mid + half * np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    o = corners - centre
    # a corner at offset o is at depth (d - o·back); it fits when |o·right| <= depth * tan_h, etc.
    need = np.maximum(np.abs(o @ right) / tan_h, np.abs(o @ up) / tan_v) + o @ back
    reach = float(np.linalg.norm(np.abs(mid - centre) + half))  # the farthest corner from the centre
    dist = max(float(need.max()), reach * 1.05 + probe.near)
    far = max(1000.0, 10.0 * dist)
    return Camera(position=tuple(centre + dist * back), lookat=tuple(centre), up=(0.0, 1.0, 0.0),
                  fov=fov, far=far)


class FollowCamera:
    """A camera that follows a moving point cloud (``[render] camera = "follow"``) or
    turns around it (``"orbit"``), one call per video frame.

    The look-at point and the distance relax towards auto_frame's with time constant
    ``tau`` [s] of video time, c ← c + (1 − exp(−Δt/τ)) (c_target − c), so the picture
    does not jitter; the distance is then raised, if needed, until every corner of the
    current bounds fits (auto_frame with the smoothed centre), so nothing leaves the frame.

    Args:
        aspect: image width / height.
        fps: video frames per second [1/s] (Δt = 1 / fps).
        orbit_period: seconds of video per turn for "orbit"; None: a fixed azimuth.
    """

    def __init__(self, aspect: float, fps: float, tau: float = 0.5, orbit_period: float | None = None,
                 fov: float = 45.0):
        self.aspect, self.fov, self.orbit_period = aspect, fov, orbit_period
        self.blend = 1.0 - math.exp(-1.0 / (fps * tau))
        self.dt = 1.0 / fps
        self.frame = 0
        self.centre: np.ndarray | None = None
        self.distance = 0.0

    def update(self, points) -> Camera:
        """The camera for the next frame, framing ``points`` [m] (N, 3) (bounds and floor)."""
        azimuth = 25.0
        if self.orbit_period:
            azimuth += 360.0 * self.frame * self.dt / self.orbit_period
        self.frame += 1
        target = auto_frame(points, self.aspect, self.fov, azimuth=azimuth)
        goal = np.asarray(target.lookat)
        goal_distance = float(np.linalg.norm(np.subtract(target.position, target.lookat)))
        if self.centre is None:
            self.centre, self.distance = goal, goal_distance
        else:
            self.centre = self.centre + self.blend * (goal - self.centre)
            self.distance += self.blend * (goal_distance - self.distance)
        fits = auto_frame(points, self.aspect, self.fov, azimuth=azimuth, centre=self.centre)
        need = float(np.linalg.norm(np.subtract(fits.position, fits.lookat)))
        self.distance = max(self.distance, need)
        back = (np.asarray(fits.position) - self.centre) / need
        return Camera(position=tuple(self.centre + self.distance * back), lookat=tuple(self.centre),
                      up=(0.0, 1.0, 0.0), fov=self.fov, far=max(1000.0, 10.0 * self.distance))


def in_view(camera: Camera, points, width: int, height: int) -> np.ndarray:
    """Whether each point [m] (N, 3) projects inside the picture, in front of the near plane, bool (N,)."""
    xy, depth = camera.project(points, width, height)
    with np.errstate(invalid="ignore"):
        return ((depth > camera.near) & (xy[:, 0] >= 0) & (xy[:, 0] <= width)
                & (xy[:, 1] >= 0) & (xy[:, 1] <= height))
