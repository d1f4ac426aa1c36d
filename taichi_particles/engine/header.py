"""What a trajectory of a Simulation stores once, besides its frames (io/trajectory.py lists it)."""
from __future__ import annotations

import numpy as np

from ..render.scenery import colliders_json
from ..scene.meshes import mesh_members, mesh_surfaces
from .emitters.emitter import emitters_json


def start_static(sim) -> dict:
    """What a trajectory of `sim` stores once, besides its frames."""
    static = {"springs": np.zeros((0, 2), np.int64)}
    for name in ("color", "radius"):  # stored once unless a pass changes them (then every frame has them)
        if name not in sim.state.frame_keys:
            static[name] = sim.arrays[name].astype(np.float32)
    for force in sim.model.nary:
        static.update(force.topology())
    surfaces = mesh_surfaces(sim.scene)
    if surfaces is not None:  # cloths and soft bodies: triangles (T, 3), back_color (T, 3)
        static["triangles"], static["back_color"] = surfaces
        static["mesh_members"] = mesh_members(sim.scene)  # drawn as the surface, not as balls and lines
    static["ground"] = np.asarray(floor_heights(sim.scene), dtype=np.float64)
    static["render"] = sim.scene.render.model_dump_json()
    static["colliders"] = colliders_json(sim.scene)  # so `render TRAJ` redraws them (scenery.py)
    static["scene"] = sim.scene.model_dump_json()  # the validated scene, so `plot TRAJ energy` rebuilds it (energy.py)
    if sim.emitters:  # how to draw each pool's slots: offset, capacity, blend, streak (JSON)
        static["emitters"] = emitters_json(sim)
    return static


def floor_heights(scene) -> list[float]:
    """Heights [m] of the scene's colliders that are horizontal floors (drawn as ground)."""
    heights = [cls.floor_height(params) for cls, params in scene.typed_params("colliders")]
    return [h for h in heights if h is not None]
