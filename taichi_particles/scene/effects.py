"""Effect presets for `[[emitters]] effect = "..."`: defaults for the keys a scene leaves out.

A preset only fills emitter keys; the forces an effect wants are ordinary
`[[forces]]` entries the scene adds (fire and smoke: `buoyancy`, `turbulence`;
smoke in a crosswind: `drag` with `air_velocity`; sparks: `gravity` and a floor).

- fire: hot (1500–1900 K) particles that cool exponentially, coloured by the
  blackbody-like ramp below, drawn additively (overlapping flames add light);
- smoke: grey, grows threefold and fades in and out over a long life, alpha blended;
- sparks: fast, short-lived, drawn as short additive streaks along their velocity,
  dying on the third bounce and losing 30% of their life at each.
"""

BLACKBODY = [
    [600.0, 0.0, 0.0, 0.0],
    [900.0, 0.45, 0.04, 0.0],
    [1200.0, 0.85, 0.22, 0.02],
    [1500.0, 1.0, 0.5, 0.08],
    [1800.0, 1.0, 0.78, 0.3],
    [2200.0, 1.0, 0.94, 0.72],
]
"""[[T (K), r, g, b], ...]: the colour of a glowing body by temperature, shaped after a
blackbody's (dark below ~600 K, red, orange, yellow, white-hot above 2000 K), with the
brightness falling as the body cools, so cooling fire fades out under additive blending"""

PRESETS = {
    "fire": {
        "blend": "additive", "opacity": 0.55,
        "shape": {"type": "disk", "radius": 0.2},
        "lifespan": [0.7, 1.3], "speed": [0.2, 0.6], "spread": 15.0, "size": [0.06, 0.1],
        "temperature": [1500.0, 1900.0], "cooling": 1.1,
        "color_over_temperature": BLACKBODY,
        "size_over_life": [[0.0, 0.5], [0.25, 1.0], [1.0, 0.35]],
        "mass": 0.01,
    },
    "smoke": {
        "blend": "alpha", "opacity": 0.35,
        "shape": {"type": "disk", "radius": 0.15},
        "lifespan": [3.0, 4.5], "speed": [0.2, 0.45], "spread": 12.0, "size": [0.08, 0.12],
        "color": [[0.32, 0.32, 0.34], [0.5, 0.5, 0.52]],
        "temperature": [500.0, 650.0], "cooling": 0.4,
        "size_over_life": [[0.0, 0.6], [1.0, 3.0]],
        "opacity_over_life": [[0.0, 0.0], [0.15, 1.0], [0.6, 0.6], [1.0, 0.0]],
        "mass": 0.01,
    },
    "sparks": {
        "blend": "additive", "opacity": 1.0, "streak": 0.025,
        "lifespan": [0.8, 1.6], "speed": [4.0, 8.0], "spread": 20.0, "size": 0.012,
        "color": [[1.0, 0.9, 0.55], [1.0, 0.65, 0.2]],
        "color_over_life": [[0.0, 1.0, 0.95, 0.75], [0.5, 1.0, 0.62, 0.16], [1.0, 0.55, 0.08, 0.0]],
        "on_collision": [{"kill_after": 3, "life_loss": 0.3}],
        "mass": 0.001,
    },
}
"""emitter keys by effect name"""
