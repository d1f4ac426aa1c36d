"""One Taichi runtime for the whole test session (ti.init is process-global)."""
import pytest

from taichi_particles import runtime


@pytest.fixture(scope="session", autouse=True)
def taichi_runtime():
    runtime.init("cpu")
    yield
