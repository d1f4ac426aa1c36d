"""Headless rendering: camera math, one renderer interface with a software (Taichi
kernels, any arch) and a GGUI (Vulkan) implementation, frame writers and a benchmark.

Nothing here creates Taichi fields or windows at import; renderers are created
after ``taichi_particles.init()``.  Pick one with :func:`make_renderer`.
"""
from .base import BLENDS, Renderer
from .bench import bench_render
from .camera import Camera, auto_frame
from .ggui import GGUIRenderer
from .probe import make_renderer, probe_info, vulkan_available
from .software import SoftwareRenderer
from .video import FrameWriter

__all__ = ["BLENDS", "Camera", "FrameWriter", "GGUIRenderer", "Renderer", "SoftwareRenderer", "auto_frame",
           "bench_render", "make_renderer", "probe_info", "vulkan_available"]
