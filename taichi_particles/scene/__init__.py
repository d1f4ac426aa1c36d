"""Scene description: schema (one validator for files and API) and file loading."""
from .loader import load_scene
from .schema import Scene

__all__ = ["Scene", "load_scene"]
