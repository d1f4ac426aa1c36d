"""Rutherford scattering: charges shot past a fixed nucleus at six impact parameters leave on
hyperbolas, each at the angle θ = 2 atan(k q₁q₂ / (μ v∞² b)) printed beside the measured one.

A light charge q₁ (mass m) flies at a nucleus of charge q₂, pinned at the origin (infinitely
heavy: μ = m), with speed v∞ on a line b away from it. Coulomb's repulsion bends its path into
a hyperbola; energy and angular momentum fix the angle between the asymptotes,

    tan(θ/2) = k q₁q₂ / (μ v∞² b)      (Rutherford 1911),

from 152° at b = 0.25 to 28° at b = 4 (k q₁q₂ = 1, μ = 1, v∞ = 1: the head-on distance of
closest approach is 2 k q₁q₂ / (μ v∞²) = 2). The charges start 400 away (x = −400) and are
measured when 400 away again: θ is the direction of their velocity there, and the formula
uses v∞ and b from the start's energy and angular momentum (the start is not at infinity),
as tests/test_spatial.py does. So that the projectiles do not deflect each other on their long
flight, each carries q₁ = 10⁻⁶ against the nucleus's q₂ = 10⁶: their mutual k q₁² is 10¹² times
weaker. The video shows the middle of the flight (within 22 of the nucleus), the trails the
paths, and a table of each measured angle (once it has left) beside the formula's.
tests/test_md_demos.py checks each measured angle against the formula to 0.05°.
"""
import math
import sys

import numpy as np

from taichi_particles import Scene

K, Q_NUCLEUS, Q_PROJECTILE, MASS, SPEED = 1.0, 1e6, 1e-6, 1.0, 1.0  # k q₁q₂ = 1, μ = m = 1, v0 = 1
IMPACT = (0.25, 0.5, 1.0, 1.5, 2.5, 4.0)  # b [m]
FAR = 400.0  # [m]: start at x = −FAR, measured at r = FAR
VIEW = 22.0  # [m]: frames are filmed while a projectile is within |x|, |y| < VIEW of the nucleus (beyond the picture)
DT, EVERY = 0.02, 8  # [s], steps per movie frame (0.16 s of flight: 30 fps shows 4.8 s per second; --small: 3×)
COLORS = ((1.0, 0.35, 0.3), (1.0, 0.65, 0.2), (0.95, 0.9, 0.3), (0.4, 0.9, 0.45), (0.3, 0.75, 1.0), (0.7, 0.5, 1.0))
STILL = 1.0  # the gallery's still: the last frame


def build(small: bool = False) -> Scene:
    """The nucleus (particle 0, pinned) and one projectile per impact parameter."""
    impact = IMPACT[::2] if small else IMPACT
    far = FAR / 4 if small else FAR
    steps = int(2 * far / SPEED / DT) + 2000
    scene = Scene.create(dt=DT, steps=steps, integrator="verlet", precision="f64")
    scene.add_particles(position=[[0.0, 0.0, 0.0]], pinned=[0], charge=Q_NUCLEUS, mass=1.0,
                        color=[1.0, 0.95, 0.8], radius=0.3)
    for b, color in zip(impact, COLORS[::2] if small else COLORS):
        scene.add_particles(position=[[-far, b, 0.0]], velocity=[SPEED, 0.0, 0.0], charge=Q_PROJECTILE, mass=MASS,
                            color=list(color), radius=0.14)
    scene.add_force("coulomb", k=K)
    spec = scene.render
    spec.background, spec.ground, spec.shadows = (0.03, 0.035, 0.06), False, False
    spec.trails = 1000  # the whole path (the most trails allows)
    spec.camera = {"position": [1.5, 4.9, 26.0], "lookat": [1.5, 4.9, 0.0], "fov": 40.0}
    return scene


def expected_angle(b: float, far: float) -> float:
    """θ = 2 atan(k q₁q₂ / (μ v∞² b∞)) [rad] for a start at (−far, b) with speed SPEED: v∞ and b∞
    from energy (½ μ v∞² = ½ μ v0² + k q₁q₂ / r0) and angular momentum (μ b v0 = μ b∞ v∞)."""
    kqq, mu = K * Q_NUCLEUS * Q_PROJECTILE, MASS
    r0 = math.hypot(far, b)
    v_inf2 = SPEED**2 + 2 * kqq / (mu * r0)
    b_inf = b * SPEED / math.sqrt(v_inf2)
    return 2 * math.atan(kqq / (mu * v_inf2 * b_inf))


def film_scattering(out, small: bool = False, renderer: str = "auto", frames=None, dump=None,
                    quiet: bool = False) -> dict:
    """Shoot the projectiles, film the middle of their flight into `out` (and PNG `frames`,
    trajectory `dump`); returns {"b": impact parameters, "measured", "expected": θ [rad] each}."""
    from taichi_particles import Simulation
    from taichi_particles.app.demos import SMALL_VIDEO
    from taichi_particles.app.demos import FilmedOutputs
    from taichi_particles.render.overlays import text_lines
    from taichi_particles.render import make_renderer
    from taichi_particles.render.draw import draw_frame
    from taichi_particles.render.look import look_for_simulation
    from taichi_particles.render.overlays import Overlays

    where = "rutherford.py"
    outputs = FilmedOutputs(where, out, frames, dump)
    impact = IMPACT[::2] if small else IMPACT
    far = FAR / 4 if small else FAR
    colors = COLORS[::2] if small else COLORS
    scene = build(small)
    width, height, fps = SMALL_VIDEO if small else (scene.render.width, scene.render.height, scene.render.fps)
    scene.render.width, scene.render.height = width, height
    sim = Simulation(scene)
    # the flight, recorded while any projectile is near the nucleus (then drawn with the measured angles)
    shot, inside = [], lambda x: (np.abs(x[1:, :2]) < VIEW).all(axis=1).any()
    sim.step(int((far - VIEW - 2) / SPEED / DT))  # the approach, unfilmed
    while True:
        sim.step(EVERY * (3 if small else 1))
        frame = sim.snapshot()
        if inside(frame["x"]):
            shot.append((sim.time, frame))
        elif shot:
            break
    while (np.linalg.norm(sim.positions()[1:], axis=1) < far).any():  # out to r = far
        sim.step(200)
    v = sim.velocities()[1:]
    measured = np.arctan2(v[:, 1], v[:, 0])
    expected = np.array([expected_angle(b, far) for b in impact])
    look = look_for_simulation(sim)
    draw, _ = make_renderer(renderer, width, height)
    trails = Overlays(look.spec, sim.state.n)
    outputs.start(sim, fps)
    for k, (t, frame) in enumerate(shot):
        outputs.record(t, frame)
        image = draw_frame(draw, look, frame, overlays=trails, t=t)
        trails.advance()
        x, u = frame["x"][1:], frame["v"][1:]
        done = ((x * u).sum(1) > 0) & (np.linalg.norm(x, axis=1) > 10)  # on its way out, past r = 10
        size = max(9, height // 32)
        step = round(size * 1.35)
        title = [("Rutherford scattering off a fixed nucleus", (0.92, 0.92, 0.92)),
                 ("k q₁q₂ = 1, μ = 1, v∞ ≈ 1; θ measured 400 away", (0.7, 0.7, 0.74))]
        table = [("   b     measured θ    2 atan(kq₁q₂/(μv∞²b))", (0.75, 0.75, 0.78))]
        for b, color, seen, got, want in zip(impact, colors, done, measured, expected):
            got_text = f"{math.degrees(got):7.2f}°" if seen else "      …  "
            table.append((f"{b:5.2f}    {got_text}          {math.degrees(want):7.2f}°", color))
        if small:
            table = [(f"b {b:.2f}: {math.degrees(got):.2f}° | {math.degrees(want):.2f}°" if seen else f"b {b:.2f}: … | "
                      f"{math.degrees(want):.2f}°", color) for b, color, seen, got, want in
                     zip(impact, colors, done, measured, expected)]
        else:
            image = text_lines(image, title, at=(None, height - len(title) * step - step // 2), size=size)
        x0 = width - (round(0.4 * width) if not small else 150)
        image = text_lines(image, table, at=(x0, height - len(table) * step - step // 2), size=size)
        outputs.write(image)
    outputs.close()
    draw.close()
    if not quiet:
        for b, got, want in zip(impact, measured, expected):
            print(f"{where}: b = {b:4.2f}: θ = {math.degrees(got):7.3f}° measured, "
                  f"{math.degrees(want):7.3f}° by the formula")
        print(f"{where}: wrote {len(shot)} frames to {', '.join(str(q) for q in (out, frames) if q)}")
    return {"b": np.array(impact), "measured": measured, "expected": expected}


def main(argv=None) -> int:
    """Write the video (python demos/rutherford.py --help for the options); returns the exit status."""
    from taichi_particles.app.demos import filmed_demo_main

    return filmed_demo_main(film_scattering, "rutherford", __doc__, "three projectiles from 100 away at 320×180 (the tests')", argv)


if __name__ == "__main__":
    sys.exit(main())
