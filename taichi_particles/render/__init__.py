"""Headless rendering: camera math, a renderer interface with a software (Taichi kernels)
and a GGUI (Vulkan) implementation, and video/PNG/GIF frame writers.

Nothing here creates Taichi fields or windows at import; renderers are created
after ``taichi_particles.init()``.
"""
from .base import BLENDS, Renderer
from .camera import Camera, auto_frame
from .probe import make_renderer, probe_info, vulkan_available
from .software import SoftwareRenderer
from .video import FrameWriter

__all__ = ["BLENDS", "Camera", "FrameWriter", "Renderer", "SoftwareRenderer", "auto_frame",
           "make_renderer", "probe_info", "vulkan_available"]
