"""Smoke from a chimney in a crosswind, curling through a vortex downwind.

The smoke is warm, so buoyancy lifts it (f = m β (T − T_ambient) up, T cooling as
T0 exp(−cooling·age)); drag in the wind, f = −k_d (v − u_air), pulls its velocity
towards the crosswind u_air; a Lamb–Oseen vortex about the z axis downwind,
u = Γ/(2π r) (1 − exp(−r²/r_c²)) θ̂, rolls the plume over as it passes.
"""
import sys

from taichi_particles import Scene, demo_main

WIND = (1.0, 0.0, 0.0)  # [m/s], u_air: the crosswind, towards +x
VORTEX = {"center": [1.4, 2.7, 0.0], "axis": [0.0, 0.0, 1.0], "strength": -14.0, "falloff": 0.5, "k": 0.03}
CHIMNEY = {"center": [0.0, 1.0, 0.0], "half_extents": [0.22, 1.0, 0.22]}  # [m]: its top at y = 2
SMOKE_MASS = 0.01  # [kg]


def build(small: bool = False) -> Scene:
    """Smoke from a chimney in a crosswind with a vortex."""
    scene = Scene.create(dt=1 / 120, duration=2.5 if small else 9.0, seed=5)
    scene.add_emitter(effect="smoke", capacity=1600, rate=150 if small else 320, position=[0.0, 2.08, 0.0],
                      shape={"type": "disk", "radius": 0.16}, speed=[0.4, 0.7], mass=SMOKE_MASS,
                      color=[[0.22, 0.22, 0.24], [0.38, 0.38, 0.4]], opacity=0.4,
                      temperature=[600.0, 700.0], cooling=0.3, lifespan=[3.5, 4.5])
    scene.add_force("buoyancy", beta=0.005, ambient=300.0)  # [m/s²/K], [K]
    scene.add_force("drag", kd=0.02, air_velocity=list(WIND))  # [N·s/m]: relaxes to the wind at kd/m = 2 /s
    scene.add_force("vortex", **VORTEX)
    scene.add_force("turbulence", amplitude=0.25, scale=0.4, speed=0.8, k=0.01)  # a little unsteadiness
    scene.add_collider("plane", point=[0.0, 0.0, 0.0], normal=[0.0, 1.0, 0.0], restitution=0.0, friction=0.5)
    scene.add_collider("box", **CHIMNEY, restitution=0.0, friction=0.5)
    scene.render.background = (0.42, 0.52, 0.66)  # a dull sky
    scene.render.camera = {"position": [1.8, 2.2, 7.6], "lookat": [1.8, 2.8, 0.0], "fov": 45.0}
    return scene


def main(argv=None) -> int:
    """Write the video (python demos/smoke_crosswind.py --help for the options); returns the exit status."""
    return demo_main(build, "smoke_crosswind", argv)


if __name__ == "__main__":
    sys.exit(main())
