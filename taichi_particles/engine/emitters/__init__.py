"""Emitters: pools of particle slots that give birth on the device (see emitter.py).

The scene entry is `scene/emitters.py: EmitterSpec`; `effects.py` holds the
presets (fire, smoke, sparks) and the blackbody colour ramp.
"""
