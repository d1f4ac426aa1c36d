"""Typed scene description: the one place that validates scene files and the API.

A scene file (TOML or JSON) is loaded into these models, and the Python
builder (`Scene.add_particles`, `Scene.add_force`, ...) creates the very same
models, so both paths share every check. Unknown keys are errors
(`extra="forbid"`); force and collider parameters are validated against the
parameter model that the registered type declares.
"""
from __future__ import annotations

from ..errors import SceneError, from_validation_error
from typing import Annotated, Literal

from pydantic import BaseModel, ValidationError, BeforeValidator, ConfigDict, Field, field_validator, model_validator


def _three_components(value):
    if isinstance(value, (list, tuple)) and len(value) != 3:
        raise ValueError(f"must be a 3-vector [x, y, z], got {len(value)} components")
    return value


Vec3 = Annotated[tuple[float, float, float], BeforeValidator(_three_components)]


class Strict(BaseModel):
    """Base of every scene model: unknown keys and non-finite numbers are errors."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, validate_assignment=True)


class SimulationSpec(Strict):
    dt: float = Field(gt=0, description="time step [s]")
    steps: int | None = Field(default=None, ge=0, description="number of steps")
    duration: float | None = Field(default=None, ge=0, description="simulated time [s]; steps = round(duration/dt)")
    integrator: str = "symplectic_euler"
    substeps: int | Literal["auto"] = Field(default=1, description='integrator steps per dt; "auto" picks enough for stability')
    precision: Literal["f32", "f64"] = "f32"
    seed: int = 0
    arch: Literal["cpu", "gpu", "cuda", "vulkan"] = "cpu"
    position_limit: float = Field(default=1e5, gt=0, description="watchdog bound on |x| [m]")

    @field_validator("integrator")
    @classmethod
    def _known_integrator(cls, name: str) -> str:
        from ..integrators import INTEGRATORS

        if name not in INTEGRATORS:
            raise ValueError(f"unknown integrator {name!r} (choose from: {', '.join(sorted(INTEGRATORS))})")
        return name

    @field_validator("substeps")
    @classmethod
    def _positive(cls, n):
        if isinstance(n, int) and n < 1:
            raise ValueError("must be at least 1 (or \"auto\")")
        return n

    @model_validator(mode="after")
    def _steps_xor_duration(self):
        if self.steps is not None and self.duration is not None:
            raise ValueError("give either steps or duration, not both")
        return self

    def step_count(self) -> int:
        """Number of steps to run (steps, or duration/dt rounded; default 1 s)."""
        if self.steps is not None:
            return self.steps
        return int(round((self.duration if self.duration is not None else 1.0) / self.dt))


class ParticleGroup(Strict):
    position: list[Vec3] | None = Field(default=None, description="positions [m], (n, 3)")
    count: int | None = Field(default=None, ge=1, description="number of particles drawn in box")
    box: tuple[Vec3, Vec3] | None = Field(default=None, description="[[lo], [hi]] corners [m] for random positions")
    velocity: Vec3 | list[Vec3] = Field(default=(0.0, 0.0, 0.0), description="[m/s], one 3-vector or (n, 3)")
    mass: float | list[float] = Field(default=1.0, description="[kg], scalar or (n,)")
    pinned: list[int] = Field(default_factory=list, description="indices within the group that never move")
    color: Vec3 = (0.9, 0.9, 0.9)
    radius: float = Field(default=0.02, gt=0, description="[m], for rendering and collisions")
    lifespan: float | None = Field(default=None, gt=0, description="[s]; particles die at this age")

    @model_validator(mode="after")
    def _consistent(self):
        if (self.position is None) == (self.count is None):
            raise ValueError("give either position (a list of 3-vectors) or count with box")
        if self.count is not None and self.box is None:
            raise ValueError("count needs box = [[lo], [hi]]")
        if self.box is not None and any(lo > hi for lo, hi in zip(*self.box)):
            raise ValueError("box: lo must not exceed hi")
        n = self.size
        if isinstance(self.velocity, list) and len(self.velocity) != n:
            raise ValueError(f"velocity: {len(self.velocity)} vectors for {n} particles")
        if isinstance(self.mass, list) and len(self.mass) != n:
            raise ValueError(f"mass: {len(self.mass)} values for {n} particles")
        for k in self.pinned:
            if not 0 <= k < n:
                raise ValueError(f"pinned: index {k} out of range for {n} particles")
        pinned = set(self.pinned)
        masses = self.mass if isinstance(self.mass, list) else [self.mass] * n
        for k, m in enumerate(masses):
            if m <= 0 and k not in pinned:
                raise ValueError(f"mass: particle {k} has mass {m}; unpinned particles need mass > 0")
        return self

    @property
    def size(self) -> int:
        return len(self.position) if self.position is not None else self.count


class TypedSpec(Strict):
    """A force or collider entry: `type` plus the parameters its class declares."""

    model_config = ConfigDict(extra="allow", allow_inf_nan=False)
    type: str


class SpringSet(Strict):
    pairs: list[tuple[int, int]] = Field(description="global particle indices (a, b)")
    ks: float | list[float] = Field(description="stiffness [N/m]")
    kd: float | list[float] = Field(default=0.0, description="damping [N·s/m]")
    rest_length: float | list[float] | None = Field(default=None, description="[m]; default the initial distance")

    @model_validator(mode="after")
    def _lengths(self):
        for name in ("ks", "kd", "rest_length"):
            value = getattr(self, name)
            if isinstance(value, list) and len(value) != len(self.pairs):
                raise ValueError(f"{name}: {len(value)} values for {len(self.pairs)} pairs")
        return self


class OutputSpec(Strict):
    trajectory: str | None = Field(default=None, description="path of the .npz trajectory to write")
    every: int = Field(default=1, ge=1, description="record every k steps")
    video: str | None = Field(default=None, description="path of a .mp4 or .gif to render")
    frames: str | None = Field(default=None, description="folder for PNG frames")


class CameraSpec(Strict):
    position: Vec3 = Field(description="eye [m]")
    lookat: Vec3 = (0.0, 0.0, 0.0)
    up: Vec3 = (0.0, 1.0, 0.0)
    fov: float = Field(default=45.0, gt=0, lt=180, description="vertical field of view [degrees]")


class RenderSpec(Strict):
    width: int = Field(default=1280, ge=16, le=8192)
    height: int = Field(default=720, ge=16, le=8192)
    fps: float = Field(default=30.0, gt=0)
    steps_per_frame: int | None = Field(default=None, ge=1, description="default round(1 / (fps dt))")
    camera: CameraSpec | None = Field(default=None, description="default: frames the initial particles")
    background: Vec3 = (0.08, 0.09, 0.11)
    renderer: Literal["auto", "ggui", "software"] = "auto"
    ground: bool = Field(default=True, description="draw horizontal plane colliders as a checkered floor")
    springs: bool = Field(default=True, description="draw springs as lines")


class Scene(Strict):
    """A whole scene. Build it in code with the `add_*` methods or load a file.

    Forces and colliders are `TypedSpec` entries whose parameters are checked
    against the registered class (see `forces.FORCES`, `collisions.COLLIDERS`).
    """

    simulation: SimulationSpec
    particles: list[ParticleGroup] = Field(default_factory=list)
    forces: list[TypedSpec] = Field(default_factory=list)
    springs: list[SpringSet] = Field(default_factory=list)
    colliders: list[TypedSpec] = Field(default_factory=list)
    output: OutputSpec = Field(default_factory=OutputSpec)
    render: RenderSpec = Field(default_factory=RenderSpec)

    # -- builder API: each call validates its entry, then the whole scene ----
    @classmethod
    def create(cls, dt: float, **simulation) -> "Scene":
        return validated(cls, {"simulation": dict(dt=dt, **simulation)})

    def add_particles(self, **group) -> "Scene":
        return self._append("particles", group)

    def add_force(self, type: str, **params) -> "Scene":
        return self._append("forces", dict(type=type, **params))

    def add_springs(self, pairs, ks, kd=0.0, rest_length=None) -> "Scene":
        return self._append("springs", dict(pairs=pairs, ks=ks, kd=kd, rest_length=rest_length))

    def add_collider(self, type: str, **params) -> "Scene":
        return self._append("colliders", dict(type=type, **params))

    def _append(self, key: str, entry: dict) -> "Scene":
        data = self.model_dump(exclude_none=True)
        data[key].append(entry)
        new = validated(type(self), data)
        for name in type(self).model_fields:
            object.__setattr__(self, name, getattr(new, name))
        return self

    # -- derived facts --------------------------------------------------------
    @property
    def particle_count(self) -> int:
        return sum(g.size for g in self.particles)

    def typed_params(self, key: str):
        """(class, validated Params) for each force or collider entry."""
        registry = _registry(key)
        rows = []
        for k, entry in enumerate(getattr(self, key)):
            params = _params(registry, entry, (key, k))
            rows.append((registry[entry.type], params))
        return rows

    @model_validator(mode="after")
    def _cross_checks(self):
        self.typed_params("forces")
        self.typed_params("colliders")
        n = self.particle_count
        for s, springs in enumerate(self.springs):
            for p, pair in enumerate(springs.pairs):
                for index in pair:
                    if not 0 <= index < n:
                        raise SceneError(("springs", s, "pairs", p), f"particle index {index} out of range (scene has {n} particles)")
                if pair[0] == pair[1]:
                    raise SceneError(("springs", s, "pairs", p), f"a spring needs two different particles, got {list(pair)}")
        return self


def _registry(key: str) -> dict:
    if key == "forces":
        from ..forces import FORCES
        return FORCES
    from ..collisions import COLLIDERS
    return COLLIDERS


def _params(registry: dict, entry: TypedSpec, path: tuple):
    what = "force" if path[0] == "forces" else "collider"
    if entry.type not in registry:
        raise SceneError(path + ("type",), f"unknown {what} type {entry.type!r} (choose from: {', '.join(sorted(registry))})")
    params_model = registry[entry.type].Params
    try:
        return params_model.model_validate(entry.model_dump(exclude={"type"}))
    except ValidationError as err:
        raise from_validation_error(err, params_model, path) from None


def validated(model: type[BaseModel], data: dict):
    """model_validate that raises a one-line SceneError with the key path."""
    try:
        return model.model_validate(data)
    except ValidationError as err:
        raise from_validation_error(err, model) from None
