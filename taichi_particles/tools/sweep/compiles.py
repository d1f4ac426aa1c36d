"""Counting Taichi kernel compilations, for the sweep's statistics.

Taichi compiles a kernel the first time it is called with a new template instance (a
new Simulation's fields, a new renderer): `taichi.lang.kernel_impl.Kernel.materialize`
builds the kernel's IR and stores it in `Kernel.compiled_kernels[key]`. Wrapping that
method and counting the calls whose key is not stored yet counts every compilation in
this process (the package's kernels and Taichi's own from_numpy / to_numpy ones; the
offline cache shortens a compilation but it is still one).
"""
from __future__ import annotations

_count = 0
_installed = False


def install() -> None:
    """Wrap Kernel.materialize once per process (idempotent)."""
    global _installed
    if _installed:
        return
    from taichi.lang.kernel_impl import Kernel

    original = Kernel.materialize

    def counted(self, key=None, args=None, arg_features=None):
        global _count
        lookup = (self.func, 0, self.autodiff_mode) if key is None else key
        if lookup not in self.compiled_kernels:
            _count += 1
        return original(self, key, args, arg_features)

    Kernel.materialize = counted
    _installed = True


def compiles() -> int:
    """Kernel compilations in this process since install()."""
    return _count
