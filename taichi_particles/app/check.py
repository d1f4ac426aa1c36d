"""`taichi-particles check SCENE`: the stable-step report of a scene (engine/stability.py)."""


def check_scene(scene_path, overrides=()) -> int:
    """Print the stable-step report for a scene (`taichi-particles check`)."""
    from ..engine.simulation import Simulation
    from ..engine.stability import check_report
    from ..scene import load_scene

    sim = Simulation(load_scene(scene_path, overrides))
    print(f"{scene_path}: {check_report(sim)}")
    return 0
