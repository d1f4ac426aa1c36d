"""Where on its shape an emitter places a particle, and the direction it leaves along.

An emitter's frame is (a, e1, e2): a = its unit `direction`, e1 and e2 complete a
right-handed orthonormal basis. Each shape maps three uniform numbers u1..u3 to an
offset from the emitter's position [m] and a base direction (unit); the emitter
then tilts that direction at random within `spread` (a cone about it).

- point: offset 0; direction a.
- sphere (radius R): a uniform direction s (z = 1 − 2u1, φ = 2π u2); offset R s
  on the surface, R u3^(1/3) s in the volume (uniform in volume); direction a.
- disk (radius R, perpendicular to a): offset R √u1 (cos φ e1 + sin φ e2), uniform
  in area; direction a.
- box (half extents, world axes): offset (2u − 1) ∘ half_extents; direction a.
- cone (half-angle α, base radius R): a point on the base disk at fraction ρ = √u1
  of R, leaving along the cone's ray through it, tilted ρα outwards (Unity's cone);
  with R = 0, a direction uniform in the solid angle of the cone.

Every function computes in the float type `real` it is given (the emitter passes the
scene's precision): an f32 scene stores its positions and velocities in f32, and
float32 sines, cosines and roots are cheaper (README, bench emitters). Sines of polar angles are
written without cancellation (√((1 − z)(1 + z)), not √(1 − z²)), so f32 directions are
good to float32 rounding even near the axis.
"""
import math

import taichi as ti


@ti.func
def basis(a, real: ti.template()):
    """Unit vectors e1, e2 with (a, e1, e2) orthonormal, for a unit vector a (float type `real`)."""
    helper = ti.Vector([1.0, 0.0, 0.0], dt=real)
    if ti.abs(a[0]) > 0.9:
        helper = ti.Vector([0.0, 1.0, 0.0], dt=real)
    e1 = a.cross(helper).normalized()
    return e1, a.cross(e1)


@ti.func
def in_cone(a, e1, e2, half_angle, u1, u2):
    """A direction uniform in the solid angle of the cone of `half_angle` [rad] about a:
    cos θ = 1 − d with d = u1 (1 − cos α) = 2 u1 sin²(α/2), φ = 2π u2. sin θ = √(d (2 − d)):
    √(1 − cos²θ) would cancel near the axis (in f32, errors ~1e-5 rad for small θ)."""
    half = ti.sin(0.5 * half_angle)
    d = 2.0 * u1 * half * half  # 1 − cos θ, without cancellation
    cos_t = 1.0 - d
    sin_t = ti.sqrt(ti.max(0.0, d * (2.0 - d)))
    phi = 2.0 * math.pi * u2
    return cos_t * a + sin_t * (ti.cos(phi) * e1 + ti.sin(phi) * e2)


@ti.func
def sample(kind: ti.template(), surface: ti.template(), real: ti.template(), radius, half_extents, angle, a, e1, e2, u1, u2, u3):
    """(offset [m], unit direction) for a particle of a `kind` shape (see the module docstring),
    in float type `real` (that of every argument)."""
    offset = ti.Vector.zero(real, 3)
    direction = a
    phi = 2.0 * math.pi * u2
    if ti.static(kind == "sphere"):
        z = 1.0 - 2.0 * u1
        s = 2.0 * ti.sqrt(ti.max(0.0, u1 * (1.0 - u1)))  # √(1 − z²) = √((1 − z)(1 + z)), no cancellation
        unit = ti.Vector([s * ti.cos(phi), s * ti.sin(phi), z], dt=real)
        r = radius if ti.static(surface) else radius * ti.pow(u3, 1.0 / 3.0)
        offset = r * unit
    elif ti.static(kind == "disk"):
        offset = radius * ti.sqrt(u1) * (ti.cos(phi) * e1 + ti.sin(phi) * e2)
    elif ti.static(kind == "box"):
        offset = (2.0 * ti.Vector([u1, u2, u3], dt=real) - 1.0) * half_extents
    elif ti.static(kind == "cone"):
        if radius > 0:
            rho = ti.sqrt(u1)
            radial = ti.cos(phi) * e1 + ti.sin(phi) * e2
            offset = radius * rho * radial
            tilt = rho * angle
            direction = ti.cos(tilt) * a + ti.sin(tilt) * radial
        else:
            direction = in_cone(a, e1, e2, angle, u1, u2)
    return offset, direction
