"""Taichi runtime set-up: explicit, once per process.

`ti.init` is process-global and destroys every field when called again, so
the library never calls it at import. `init()` is called once (by the CLI, by
the test session fixture, or by `Simulation` on first use).
"""
from __future__ import annotations

import contextlib
import io
import os
import re
import subprocess
import sys
from functools import lru_cache

import taichi as ti

ARCHS = ("cpu", "gpu", "cuda", "vulkan")
PRECISIONS = {"f32": ti.f32, "f64": ti.f64}

_arch: str | None = None
_verbose = False


def set_verbose(on: bool) -> None:
    """--verbose: Taichi's banner, its start-up line and its compiler warnings are shown (by
    default they are not: log level ERROR, and ti.init's "Starting on arch=..." is swallowed)."""
    global _verbose
    _verbose = bool(on)
    if _arch is not None:
        ti.set_logging_level(ti.WARN if _verbose else ti.ERROR)


def verbose() -> bool:
    return _verbose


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
    if arch != "cpu":
        ok, what = probe(arch)
        if not ok:
            print(f"arch {arch!r} is not available here ({what}): running on the CPU", file=sys.stderr)
            arch = "cpu"
        else:
            print(f"arch {arch!r}: running on {what}", file=sys.stderr)
    options = dict(arch=getattr(ti, arch), offline_cache=True, log_level=ti.WARN if _verbose else ti.ERROR)
    options.update(kwargs)
    if _verbose:
        if os.environ.get("ENABLE_TAICHI_HEADER_PRINT") == "0":  # the banner import did not print
            from taichi._lib.utils import _print_taichi_header

            _print_taichi_header()
        ti.init(**options)
    else:
        with contextlib.redirect_stdout(io.StringIO()):  # "[Taichi] Starting on arch=x64"
            ti.init(**options)
    _arch = arch
    return _arch


def is_initialised() -> bool:
    return _arch is not None


def real_type(precision: str):
    """Taichi float type for a scene precision name ("f32" or "f64")."""
    return PRECISIONS[precision]


TASK_LOOP_CONFIG = {"make_cpu_multithreading_loop": False, "cpu_block_dim_adaptive": False,
                    "default_cpu_block_dim": 1}
"""Taichi settings under which a kernel's parallel loops honour ``ti.loop_config(block_dim=1)``:
one iteration per task. By default Taichi's CPU backend gives each thread one contiguous block
of at least 512 iterations of a parallel loop (transforms/make_cpu_multithreaded_range_for.cpp)
and ignores loop_config's block_dim, so a loop over 100 worlds, or 180 bands of rows, runs on
one thread. The block dim is also in the offline cache's key (the other two are not): a kernel
compiled with Taichi's defaults is never loaded for one compiled under these."""


@contextlib.contextmanager
def task_per_iteration():
    """Compile (and launch) kernels under TASK_LOOP_CONFIG, then put Taichi's settings back.
    The settings are read when a kernel compiles, at its first call with given template
    arguments: wrap every call of such a kernel, so that any compile happens under them."""
    config = ti.lang.impl.current_cfg()
    saved = {name: getattr(config, name) for name in TASK_LOOP_CONFIG}
    try:
        for name, value in TASK_LOOP_CONFIG.items():
            setattr(config, name, value)
        yield
    finally:
        for name, value in saved.items():
            setattr(config, name, value)


SOFTWARE_VULKAN = ("llvmpipe", "lavapipe", "swiftshader", "softpipe")
"""Vulkan device names of CPU emulations (no GPU behind them)"""


@lru_cache(maxsize=None)
def probe(arch: str) -> tuple[bool, str]:
    """(usable, what): start Taichi on `arch` in a subprocess, because a missing GPU
    driver can crash the process (a segfault here, with no Python error to catch).
    A Vulkan that is a CPU emulation (lavapipe) does not count: the CPU backend is faster."""
    code = (f"import taichi as ti; ti.init(arch=ti.{arch}, log_level=ti.TRACE); "
            "from taichi.lang import impl; print('ARCH', impl.current_cfg().arch.name)")
    try:
        done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired) as err:
        return False, f"probe failed: {type(err).__name__}"
    if done.returncode != 0:
        how = f"signal {-done.returncode}" if done.returncode < 0 else f"exit status {done.returncode}"
        return False, f"starting it ended with {how}"
    got = next((line.split()[1] for line in done.stdout.splitlines() if line.startswith("ARCH ")), "?")
    if got in ("x64", "arm64"):
        return False, "Taichi found no GPU and would fall back to the CPU"
    device = re.search(r'Vulkan Device "([^"]+)"', done.stdout + done.stderr)
    if got == "vulkan" and device and any(s in device.group(1).lower() for s in SOFTWARE_VULKAN):
        return False, f"its only device is {device.group(1)}, a CPU emulation of Vulkan"
    return True, got + (f" ({device.group(1)})" if device else "")
