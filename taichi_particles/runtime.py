"""Taichi runtime set-up: explicit, once per process.

`ti.init` is process-global and destroys every field when called again, so
the library never calls it at import. `init()` is called once (by the CLI, by
the test session fixture, or by `Simulation` on first use).
"""
from __future__ import annotations

import taichi as ti

ARCHS = ("cpu", "gpu", "cuda", "vulkan")
PRECISIONS = {"f32": ti.f32, "f64": ti.f64}

_arch: str | None = None


def init(arch: str = "cpu", **kwargs) -> str:
    """Initialise Taichi once for this process; later calls return the arch in use.

    Kernels are precision-generic: each scene picks its field dtype (f32 or
    f64), so one process can run scenes of both precisions.
    """
    global _arch
    if _arch is not None:
        return _arch
    if arch not in ARCHS:
        raise ValueError(f"unknown arch {arch!r} (choose from: {', '.join(ARCHS)})")
    options = dict(arch=getattr(ti, arch), offline_cache=True, log_level=ti.WARN)
    options.update(kwargs)
    ti.init(**options)
    _arch = arch
    return _arch


def is_initialised() -> bool:
    return _arch is not None


def real_type(precision: str):
    """Taichi float type for a scene precision name ("f32" or "f64")."""
    return PRECISIONS[precision]
