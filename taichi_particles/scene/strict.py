"""The base of every scene model (its own module, so schema.py and meshes.py share it)."""
from pydantic import BaseModel, ConfigDict


class Strict(BaseModel):
    """Base of every scene model: unknown keys and non-finite numbers are errors."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, validate_assignment=True)
