"""Interactive window (`run --show`): watch a simulation live and tune it.

Mouse: left-drag orbits, right-drag (or W/S) zooms. Keys: space pauses,
"." advances one frame while paused, R resets, Esc quits. Sliders change the
scene's tunable parameters (forces, colliders, emitters: rate, lifespan, speed,
spread, ...) in the running simulation; they live in fields, so nothing recompiles.
"""
import math
import os

import numpy as np
import taichi as ti

from ..errors import OptionError, ParameterError, SimulationBlowUp
from ..render import Camera

HELP = ("left-drag: orbit, right-drag or W/S: zoom", "space: pause, '.': step, R: reset, Esc: quit")


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


class Orbit:
    """A camera on a sphere around `lookat`: azimuth and elevation [degrees], distance [m]."""

    def __init__(self, camera: Camera):
        offset = np.subtract(camera.position, camera.lookat)
        self.lookat, self.fov = np.asarray(camera.lookat, float), camera.fov
        self.distance = float(np.linalg.norm(offset))
        self.azimuth = math.degrees(math.atan2(offset[0], offset[2]))
        self.elevation = math.degrees(math.asin(np.clip(offset[1] / max(self.distance, 1e-12), -1, 1)))

    def drag(self, dx: float, dy: float) -> None:
        """Orbit by a cursor move (dx, dy) in window fractions."""
        self.azimuth -= 180.0 * dx
        self.elevation = float(np.clip(self.elevation - 90.0 * dy, -89.0, 89.0))

    def zoom(self, factor: float) -> None:
        self.distance = float(np.clip(self.distance * factor, 1e-3, 1e6))

    def camera(self) -> Camera:
        az, el = math.radians(self.azimuth), math.radians(self.elevation)
        back = np.array([math.cos(el) * math.sin(az), math.sin(el), math.cos(el) * math.cos(az)])
        return Camera(position=tuple(self.lookat + self.distance * back), lookat=tuple(self.lookat), fov=self.fov,
                      far=max(1000.0, 10 * self.distance))


EMITTER_SLIDERS = ("rate", "lifespan", "speed", "spread", "size", "opacity", "cooling", "inherit_velocity")
"""an emitter's keys that get sliders (each end of a range gets one)"""
EMITTER_TOP = {"spread": 180.0, "opacity": 1.0}


def slider_range(sim, path: str, value: float) -> tuple[float, float]:
    """Bounds for a parameter's slider: its declared limits (ge/le...), else around the value
    (emitter numbers are never negative: from 0)."""
    owner, name = sim.owner(path), path.split(".")[2]
    lo, hi = value - 2 * abs(value) - 1, value + 2 * abs(value) + 1
    if path.startswith("emitters"):
        lo, hi = 0.0, EMITTER_TOP.get(name, hi)
    for rule in type(owner.params).model_fields[name].metadata:
        lo = next((getattr(rule, a) for a in ("ge", "gt") if getattr(rule, a, None) is not None), lo)
        hi = next((getattr(rule, a) for a in ("le", "lt") if getattr(rule, a, None) is not None), hi)
    return float(lo), float(hi)


def slider_label(sim, path: str) -> str:
    """A short label, e.g. "forces.0.g.1" -> "gravity 0 g.y", "emitters.0.speed.1" -> "emitter 0 speed.hi"."""
    key, index, name, *component = path.split(".")
    owner = sim.owner(path)
    if component:
        ranged = key == "emitters" and len(getattr(owner.params, name)) == 2
        component = [("lo", "hi")[int(component[0])] if ranged else "xyz"[int(component[0])]]
    return f"{owner.type_name} {index} {name}" + ("." + component[0] if component else "")


def has_slider(sim, path: str) -> bool:
    """Forces' float parameters, colliders' contact parameters, emitters' EMITTER_SLIDERS."""
    from ..engine.collisions.base import ContactParams

    key, _, name = path.split(".")[:3]
    if key == "emitters":
        return name in EMITTER_SLIDERS
    if key == "colliders":
        return name in ContactParams.model_fields
    return type(sim.owner(path).params).model_fields[name].annotation is not int  # no float slider for a seed


def show(sim, look, steps_per_frame: int, max_frames: int | None = None) -> int:
    """Run `sim` in a window until it is closed (or `max_frames` frames). Returns frames shown."""
    from ..render.draw import draw_frame
    from ..render.ggui import GGUIRenderer

    renderer = GGUIRenderer(look.spec.width, look.spec.height, show_window=True)
    window, gui = renderer.window, renderer.window.get_gui()
    orbit = Orbit(look.camera)
    ranges = {path: slider_range(sim, path, value) for path, value in sim.tunables() if has_slider(sim, path)}
    labels = {path: slider_label(sim, path) for path in ranges}
    paused, status, notice, frames, last_cursor = False, "", "", 0, None
    while window.running and (max_frames is None or frames < max_frames):
        advance = not paused
        for event in window.get_events(ti.ui.PRESS):
            if event.key == ti.ui.ESCAPE:
                window.running = False
            elif event.key == " ":
                paused = not paused
            elif event.key == ".":
                advance = True
            elif event.key in ("r", "R"):
                sim.reset()
                status = ""
        if window.is_pressed("w"):
            orbit.zoom(0.97)
        if window.is_pressed("s"):
            orbit.zoom(1.03)
        cursor = window.get_cursor_pos()
        if last_cursor is not None and window.is_pressed(ti.ui.LMB):
            orbit.drag(cursor[0] - last_cursor[0], cursor[1] - last_cursor[1])
        if last_cursor is not None and window.is_pressed(ti.ui.RMB):
            orbit.zoom(math.exp(2.0 * (cursor[1] - last_cursor[1])))
        last_cursor = cursor
        if advance and not status:
            try:
                sim.step(steps_per_frame)
            except SimulationBlowUp as err:
                status, paused = str(err), True
        look.camera = orbit.camera()
        snapshot = sim.snapshot()
        with gui.sub_window("taichi_particles", 0.01, 0.01, 0.5, 0.16 + 0.06 * len(ranges)):
            for line in HELP:
                gui.text(line)
            gui.text(f"t = {sim.time:.3f} s, step {sim.step_count}" + ("  [paused]" if paused else ""))
            for line in (status, notice):
                if line:
                    gui.text(line[:120])
            current = dict(sim.tunables())
            for path, (lo, hi) in ranges.items():
                value = current[path]
                new = gui.slider_float(labels[path], value, lo, hi)
                if new != value:
                    try:
                        sim.set_param(path, new)
                        notice = ""
                    except ParameterError as err:  # e.g. a range's lo dragged above its hi: say so, run on
                        notice = str(err)
        draw_frame(renderer, look, snapshot, present=True)
        frames += 1
    renderer.close()
    return frames


def show_scene(scene_path, overrides=(), max_frames=None) -> int:
    """`taichi-particles run --show SCENE`: the scene in an interactive window."""
    from ..engine.simulation import Simulation
    from ..render.look import look_for_simulation
    from ..render.movie import steps_per_frame
    from ..scene import load_scene

    if not has_display():  # before any work
        raise OptionError((), "--show needs a display (DISPLAY is not set); render headless with --out video.mp4",
                          file=str(scene_path))
    scene = load_scene(scene_path, overrides)
    sim = Simulation(scene)
    frames = show(sim, look_for_simulation(sim), steps_per_frame(scene.render, sim.dt), max_frames)
    print(f"{scene_path}: showed {frames} frames, {sim.step_count} steps")
    return 0
