"""Headless rendering: camera math, one renderer interface with a software (Taichi kernels,
any arch) and a GGUI (Vulkan) implementation, what a frame shows (look.py), drawing a frame
(draw.py), videos (movie.py) and frame writers.

Nothing here creates Taichi fields or windows at import; renderers are created
after ``taichi_particles.init()``.  Pick one with :func:`make_renderer`.
"""
from .base import BLENDS, Renderer
from .camera import Camera, auto_frame
from .frame_writer import FrameWriter
from .ggui import GGUIRenderer
from .probe import make_renderer, probe_info, vulkan_available
from .software import SoftwareRenderer

__all__ = ["BLENDS", "Camera", "FrameWriter", "GGUIRenderer", "Renderer", "SoftwareRenderer", "auto_frame",
           "make_renderer", "probe_info", "vulkan_available"]
