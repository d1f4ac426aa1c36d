"""Typed scene description: the one place that validates scene files and the API.

A scene file (TOML or JSON) is loaded into these models, and the Python
builder (`Scene.add_particles`, `Scene.add_force`, ...) creates the very same
models, so both paths share every check. Unknown keys are errors
(`extra="forbid"`); force and collider parameters are validated against the
parameter model that the registered type declares.
"""
from __future__ import annotations

import re
import warnings
import weakref
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, ValidationError, field_validator, model_validator

from ..errors import SceneError, SceneWarning, from_validation_error
from ..registry import COLLIDERS, FORCES, INTEGRATORS
from ..types import (
    FLOAT_MAX,
    FLOAT_TINY,
    I32_MAX,
    Color,
    Int,
    OneOrListNonNegative,
    OneOrListReal,
    OneOrListVec3,
    Real,
    Vec3,
    norm,
)
from .emitters import EmitterSpec
from .flocks import FlockSpec
from .fluids import FluidSpec
from .particle_file import particle_state
from .meshes import ClothSpec, RopeSpec, SoftBodySpec, mesh_specs
from .strict import Strict

__all__ = ["Scene", "validated"]

MAX_SUBSTEPS = 1_000_000
"""substeps per step; more is a typo (and 2**31 overflows the kernels' 32-bit counter)"""
MAX_STEPS = 2**40
"""steps per run (≈ 1.1e12; the step counter is a 64-bit integer)"""
MAX_SEED = 2**63 - 1


class BoxSpec(Strict):
    """A simulation box: periodic axes wrap positions and make spatial forces use minimum images."""

    lo: Vec3 = Field(description="lower corner [m]")
    hi: Vec3 = Field(description="upper corner [m]")
    periodic: tuple[bool, bool, bool] = Field(default=(True, True, True),
                                              description="per axis: wrap (true) or leave open (false: close it with colliders)")

    @model_validator(mode="after")
    def _ordered(self):
        if any(not lo < hi for lo, hi in zip(self.lo, self.hi)):
            raise ValueError(f"lo must be below hi on every axis, got lo = {list(self.lo)}, hi = {list(self.hi)}")
        return self

    @property
    def size(self) -> tuple[float, float, float]:
        """edge lengths L [m] per axis"""
        return tuple(hi - lo for lo, hi in zip(self.lo, self.hi))


class NeighbourSpec(Strict):
    """How spatial forces find their neighbours (engine/neighbours.py)."""

    method: Literal["grid", "all_pairs"] = Field(
        default="grid", description='"grid": a cell grid and Verlet lists; "all_pairs": every pair (small scenes, tests)')
    skin: Real | None = Field(default=None, gt=0, description="[m] added to the largest cutoff; lists are rebuilt when "
                                                              "a particle has moved half of it (default 0.12 × cutoff)")
    max: Int | None = Field(default=None, ge=1, le=4096, description="neighbours stored per particle (default from the "
                                                                      "density); particles with more walk the cells instead")
    sorted: bool = Field(default=True, description="the force passes read positions from a copy in cell order (cache "
                                                   "locality; slots keep their meaning): the same bits either way")


class SimulationSpec(Strict):
    dt: Real = Field(gt=0, description="time step [s]")
    steps: Int | None = Field(default=None, ge=0, description="number of steps, at most 2**40")
    duration: Real | None = Field(default=None, ge=0, description="simulated time [s]; steps = round(duration/dt)")
    integrator: str = Field(default="symplectic_euler", description="a registered integrator: explicit_euler, "
                            "symplectic_euler, midpoint, rk4, verlet, implicit_euler, or your own")
    substeps: Int | Literal["auto"] = Field(default=1, description='integrator steps per dt; "auto" picks enough for stability')
    precision: Literal["f32", "f64"] = Field(default="f32", description="float32 or float64 fields")
    seed: Int = Field(default=0, ge=0, le=MAX_SEED, description="random seed for box-drawn positions")
    arch: Literal["cpu", "gpu", "cuda", "vulkan"] = Field(
        default="cpu", description="Taichi backend; an unavailable one falls back to the CPU")
    position_limit: Real = Field(default=1e5, gt=0, description="watchdog bound on each |x_c| [m]")
    cg_tolerance: Real = Field(default=1e-6, gt=0, lt=1, description="implicit_euler: CG stops at this relative residual")
    cg_max_iterations: Int = Field(default=200, ge=1, le=100_000, description="implicit_euler: CG iteration cap per step")
    box: BoxSpec | None = Field(default=None, description="{ lo, hi, periodic }: a periodic (or partly open) box")
    neighbours: NeighbourSpec = Field(default_factory=NeighbourSpec, description="neighbour search of spatial forces")
    boltzmann: Real = Field(default=1.0, gt=0, description="k_B [J/K] for [[particles]] temperature (1: reduced units; "
                                                            "1.380649e-23 in SI)")
    cg_preconditioner: Literal["auto", "jacobi", "gauss_seidel", "multigrid"] = Field(
        default="auto", description='implicit_euler: CG preconditioner; "auto": symmetric Gauss-Seidel where the step '
                                    'runs serially (small scenes), Jacobi where it runs in parallel; "multigrid": a '
                                    'smoothed-aggregation V-cycle (large cloths)')

    @field_validator("integrator")
    @classmethod
    def _known_integrator(cls, name: str) -> str:
        if name not in INTEGRATORS:
            raise ValueError(f"unknown integrator {name!r} (choose from: {', '.join(sorted(INTEGRATORS))})")
        return name

    @field_validator("steps")
    @classmethod
    def _not_too_many(cls, n):
        if n is not None and n > MAX_STEPS:
            raise ValueError(f"must be at most 2**40 = {MAX_STEPS}, got {n}")
        return n

    @field_validator("substeps", mode="before")
    @classmethod
    def _whole_or_auto(cls, n):
        if isinstance(n, str) and n != "auto":
            raise ValueError(f'must be a whole number ≥ 1 or "auto", got {n!r}')
        return n

    @field_validator("substeps")
    @classmethod
    def _positive(cls, n):
        if isinstance(n, int) and n < 1:
            raise ValueError("must be at least 1 (or \"auto\")")
        if isinstance(n, int) and n > MAX_SUBSTEPS:
            raise ValueError(f"must be at most {MAX_SUBSTEPS}, got {n}: more is surely a typo, and from 2**31 on "
                             "the kernels' 32-bit counter wraps and nothing moves; use a smaller dt")
        return n

    @model_validator(mode="after")
    def _consistent(self):
        if self.steps is not None and self.duration is not None:
            raise ValueError("give either steps or duration, not both")
        tiny, big, name = FLOAT_TINY[self.precision], FLOAT_MAX[self.precision], _float_name(self.precision)
        if self.dt < tiny:
            raise ValueError(f"dt: {self.dt:.3g} s is below the smallest normal {name} ({tiny:.3g}); it would round to 0")
        if self.dt >= big:
            raise ValueError(f"dt: {self.dt:.3g} s does not fit in {name} (max {big:.3g})")
        if self.position_limit >= big:
            raise ValueError(f"position_limit: {self.position_limit:g} m does not fit in {name} (max {big:.3g}); "
                             "use a smaller limit or precision = \"f64\"")
        implied = (1.0 if self.duration is None else self.duration) / self.dt  # may be inf: no int() before the check
        if self.steps is None and implied > MAX_STEPS:
            key, what = ("duration", "duration / dt") if self.duration is not None else ("dt", "1 s (default duration) / dt")
            raise ValueError(f"{key}: {what} is {implied:.3g} steps, more than 2**40; use a larger dt")
        return self

    def step_count(self) -> int:
        """Number of steps to run (steps, or duration/dt rounded; default 1 s)."""
        if self.steps is not None:
            return self.steps
        return int(round((self.duration if self.duration is not None else 1.0) / self.dt))


def _float_name(precision: str) -> str:
    return {"f32": "float32", "f64": "float64"}[precision]


class LatticeSpec(Strict):
    """A crystal: `cells` unit cells of `type`, edge `spacing` or from `density` (scene/lattice.py)."""

    type: Literal["sc", "bcc", "fcc"] = Field(default="fcc", description="simple, body-centred or face-centred cubic")
    cells: tuple[Int, Int, Int] = Field(description="unit cells along x, y, z")
    density: Real | None = Field(default=None, gt=0, description="atoms per unit volume [1/m³] (sets the spacing)")
    spacing: Real | None = Field(default=None, gt=0, description="unit cell edge a [m]")
    origin: Vec3 | None = Field(default=None, description="corner of the first cell [m]; default the box's lo, or 0")

    @model_validator(mode="after")
    def _one_size(self):
        if (self.density is None) == (self.spacing is None):
            raise ValueError("give either density or spacing")
        if any(c < 1 for c in self.cells):
            raise ValueError(f"cells: each count must be at least 1, got {list(self.cells)}")
        return self

    @property
    def size(self) -> int:
        from .lattice import BASES

        nx, ny, nz = self.cells
        return len(BASES[self.type]) * nx * ny * nz

    @property
    def edge(self) -> float:
        from .lattice import lattice_spacing

        return lattice_spacing(self.type, self.density, self.spacing)


SPECIES_NAME = re.compile(r"[A-Za-z0-9_]+")
"""what a species may be called"""


class ParticleGroup(Strict):
    lattice: LatticeSpec | None = Field(default=None, description="{ type, cells, density | spacing }: a crystal")
    file: str | None = Field(default=None, description="an .npz or .h5 with x (n, 3) and optionally v, mass, charge, "
                                                       "species; or a trajectory of this project (with frame)")
    frame: Int | None = Field(default=None, description="the trajectory's frame for file (default the last; negative "
                                                        "counts from the end)")
    _file_state: dict | None = PrivateAttr(default=None)
    """file's arrays (particle_file.py), read once on validation"""
    temperature: Real | None = Field(default=None, ge=0, description="[K]: Maxwell-Boltzmann velocities at exactly this "
                                                                      "temperature, zero total momentum (from the seed)")
    position: list[Vec3] | None = Field(default=None, description="positions [m], (n, 3)")
    count: Int | None = Field(default=None, ge=1, description="particles drawn in box, at most 2**31 - 1 in all")
    box: tuple[Vec3, Vec3] | None = Field(default=None, description="[[lo], [hi]] corners [m] for random positions")
    velocity: OneOrListVec3 = Field(default=(0.0, 0.0, 0.0), description="[m/s], one 3-vector or (n, 3)")
    mass: OneOrListReal = Field(default=1.0, description="[kg], scalar or (n,)")
    pinned: list[Int] = Field(default_factory=list, description="indices within the group that never move")
    charge: OneOrListReal = Field(default=0.0, description="electric charge q [C] (or any unit consistent with "
                                                          "coulomb's k), scalar or (n,)")
    species: str | list[str] | dict[str, Real] = Field(
        default="A", description='a name (letters, digits, _), a name per particle (n,), or fractions '
        '{ A = 0.8, B = 0.2 } (exact counts, shuffled from the seed): spatial forces look their parameters '
        'up by the pair of species (lennard_jones)')
    color: Color | dict[str, Color] = Field(default=(0.9, 0.9, 0.9), description="RGB in [0, 1], or one per species "
                                            "{ A = [...], B = [...] }")
    radius: Real = Field(default=0.02, gt=0, description="[m]: drawn at this size, and colliders keep the centre this far from their surface")
    lifespan: Real | None = Field(default=None, gt=0, description="[s]; particles die at this age")
    alive: bool = Field(default=True, description="false: the group's slots start dead (room for particles born later)")

    @model_validator(mode="after")
    def _consistent(self):
        if (self.position is not None) + (self.count is not None) + (self.lattice is not None) + (self.file is not None) != 1:
            raise ValueError("give one of position (a list of 3-vectors), count with box, lattice, or file")
        if self.frame is not None and self.file is None:
            raise ValueError("frame is for file (a trajectory's frame)")
        if self.file is not None:
            self._read_file()
        if self.temperature is not None and self.velocity != (0.0, 0.0, 0.0):
            raise ValueError("give either velocity or temperature (thermal velocities), not both")
        if self.position is not None and not self.position:
            raise ValueError("position: a group needs at least one particle (drop the group for none)")
        if self.count is not None and self.box is None:
            raise ValueError("count needs box = [[lo], [hi]]")
        if self.box is not None and any(lo > hi for lo, hi in zip(*self.box)):
            raise ValueError("box: lo must not exceed hi")
        n = self.size
        if isinstance(self.velocity, list) and len(self.velocity) != n:
            raise ValueError(f"velocity: {len(self.velocity)} vectors for {n} particles")
        if isinstance(self.mass, list) and len(self.mass) != n:
            raise ValueError(f"mass: {len(self.mass)} values for {n} particles")
        if isinstance(self.charge, list) and len(self.charge) != n:
            raise ValueError(f"charge: {len(self.charge)} values for {n} particles")
        self._check_species(n)
        for k in self.pinned:
            if not 0 <= k < n:
                raise ValueError(f"pinned: index {k} out of range for {n} particles")
        pinned = set(self.pinned)
        if isinstance(self.mass, list):
            bad = next(((k, m) for k, m in enumerate(self.mass) if m <= 0 and k not in pinned), None)
        else:  # one mass for all: the first unpinned particle tells (no per-particle list of n masses)
            first_free = next((k for k in range(n) if k not in pinned), None)
            bad = (first_free, self.mass) if self.mass <= 0 and first_free is not None else None
        if bad is not None:
            raise ValueError(f"mass: particle {bad[0]} has mass {bad[1]}; unpinned particles need mass > 0")
        return self

    def _read_file(self) -> None:
        """The file's arrays, read once on validation: x, and v, mass, charge, species where the
        file has them and the group does not set them to other than their defaults itself
        (values, not keys: a scene's groups are validated again from their dump as it grows)."""
        try:
            state = particle_state(self.file, self.frame)
        except ValueError as err:
            raise ValueError(f"file: {err}") from None
        given = {name for name, info in type(self).model_fields.items()
                 if name in ("velocity", "temperature", "mass", "charge", "species")
                 and getattr(self, name) != info.get_default(call_default_factory=True)}
        if "v" in state and ("velocity" in given or "temperature" in given):
            del state["v"]
        for key in ("mass", "charge", "species"):
            if key in state and key in given:
                del state[key]
        if "species" in state:
            self.__dict__["species"] = state.pop("species").tolist()  # (no re-validation of the group)
        self._file_state = state

    def file_values(self, key: str):
        """The group's values of `key` read from its file ((n, 3) or (n,) float64), or None."""
        return None if self._file_state is None else self._file_state.get(key)

    def _check_species(self, n: int) -> None:
        names = [self.species] if isinstance(self.species, str) else list(self.species)
        bad = next((name for name in names if not SPECIES_NAME.fullmatch(name)), None)
        if bad is not None:
            raise ValueError(f"species: {bad!r} is not a name of letters, digits and _")
        if isinstance(self.species, list) and len(self.species) != n:
            raise ValueError(f"species: {len(self.species)} names for {n} particles")
        if isinstance(self.color, dict):
            missing = sorted(set(names) - set(self.color))
            if missing:
                raise ValueError(f"color: no colour for species {', '.join(missing)}")
        if isinstance(self.species, dict):
            fractions = list(self.species.values())
            if not fractions or any(f < 0 for f in fractions) or abs(sum(fractions) - 1) > 1e-9:
                raise ValueError(f"species: fractions {fractions} must be ≥ 0 and add up to 1")

    @property
    def size(self) -> int:
        if self.file is not None:
            return len(self._file_state["x"])
        if self.lattice is not None:
            return self.lattice.size
        return len(self.position) if self.position is not None else self.count


class ThermostatSpec(Strict):
    """A thermostat (engine/passes/thermostat.py): a pass after each substep that steers the
    kinetic temperature of the free particles towards `temperature`."""

    type: Literal["berendsen", "langevin", "rescale"] = Field(description="how (see the pass)")
    temperature: Real | tuple[Real, Real] = Field(description="target T [K] (energy / k_B), or [start, end] "
                                                                "ramped linearly over the run")
    tau: Real = Field(default=1.0, gt=0, description="time constant [s] (berendsen, langevin; rescale: none)")

    @field_validator("temperature")
    @classmethod
    def _not_negative(cls, value):
        values = value if isinstance(value, tuple) else (value,)
        if any(t < 0 for t in values):
            raise ValueError(f"must be ≥ 0, got {value}")
        return value


class TypedSpec(Strict):
    """A force or collider entry: `type` plus the parameters its class declares."""

    model_config = ConfigDict(extra="allow", allow_inf_nan=False)
    type: str = Field(description="a registered force or collider type; its parameters follow")


class SpringSet(Strict):
    pairs: list[tuple[Int, Int]] = Field(description="global particle indices (a, b)")
    ks: OneOrListNonNegative = Field(description="stiffness [N/m], ≥ 0")
    kd: OneOrListNonNegative = Field(default=0.0, description="damping [N·s/m], ≥ 0")
    rest_length: OneOrListNonNegative | None = Field(default=None, description="[m], ≥ 0; default the initial distance")

    @model_validator(mode="after")
    def _lengths(self):
        for name in ("ks", "kd", "rest_length"):
            value = getattr(self, name)
            if isinstance(value, list) and len(value) != len(self.pairs):
                raise ValueError(f"{name}: {len(value)} values for {len(self.pairs)} pairs")
        return self


class OutputSpec(Strict):
    trajectory: str | None = Field(default=None, description="path of the .npz trajectory to write")
    every: Int | None = Field(default=None, ge=1, le=I32_MAX, description="record every k steps; default one frame "
                                                                       "per video frame ([render] fps, steps_per_frame)")
    video: str | None = Field(default=None, description="path of a .mp4 or .gif to render")
    frames: str | None = Field(default=None, description="folder for PNG frames")
    unwrapped: bool = Field(default=False, description="the trajectory also records `unwrapped` = x + image · L "
                                                       "[m] per frame (continuous paths through a periodic box)")


class CameraSpec(Strict):
    position: Vec3 = Field(description="eye [m]")
    lookat: Vec3 = Field(default=(0.0, 0.0, 0.0), description="the point looked at [m]")
    up: Vec3 = Field(default=(0.0, 1.0, 0.0), description="up direction of the picture")
    fov: Real = Field(default=45.0, gt=0, lt=180, description="vertical field of view [degrees]")

    @model_validator(mode="after")
    def _a_view_direction(self):
        forward = np.subtract(self.lookat, self.position)
        if norm(forward) < 1e-12:
            raise ValueError("lookat: must differ from position (the camera looks from position to lookat)")
        side = norm(np.cross(forward / norm(forward), self.up))
        if side < max(1e-12, 1e-6 * norm(self.up)):
            raise ValueError(f"up: {list(self.up)} is zero or parallel to the view direction (lookat - position)")
        return self


class VectorsSpec(Strict):
    particles: list[Int] = Field(min_length=1, max_length=1000, description="particle indices (slots) to draw arrows on")
    quantity: Literal["velocity", "force"] = Field(default="velocity", description="v [m/s], or the net force m·Δv/Δt [N]")
    scale: Real = Field(default=0.1, gt=0, description="arrow length per unit: [s] for velocity (m per m/s), [m/N] for force")

    @field_validator("particles")
    @classmethod
    def _indices(cls, value):
        if any(i < 0 for i in value):
            raise ValueError(f"particle indices must be >= 0, got {value}")
        return value


class RenderSpec(Strict):
    width: Int = Field(default=1280, ge=16, le=8192, description="[pixels]")
    height: Int = Field(default=720, ge=16, le=8192, description="[pixels]")
    fps: Real = Field(default=30.0, gt=0, description="frames per second of the video [1/s]")
    steps_per_frame: Int | None = Field(default=None, ge=1, le=I32_MAX, description="default round(1 / (fps dt))")
    camera: CameraSpec | Literal["follow", "orbit"] | None = Field(
        default=None, description="a table (fixed), \"follow\" (the bounds, smoothed), \"orbit\" (a turntable); "
                                  "default: follow in run --out, every frame's bounds in render TRAJ")
    background: Color = Field(default=(0.08, 0.09, 0.11), description="RGB in [0, 1]")
    renderer: Literal["auto", "ggui", "software"] = Field(
        default="auto", description="auto: GGUI on a hardware Vulkan device, else the software renderer")
    ground: bool = Field(default=True, description="draw horizontal plane colliders as a checkered floor")
    springs: bool = Field(default=True, description="draw springs as lines")
    mesh_particles: bool = Field(default=False, description="also draw mesh vertices (cloth, soft bodies) as balls")
    mesh_springs: bool = Field(default=False, description="also draw springs between two mesh vertices as lines")
    box: bool = Field(default=True, description="draw the simulation box ([simulation] box) as a wireframe")
    fluid: Literal["surface", "particles"] = Field(
        default="surface", description="draw each [[fluid]] as its liquid surface (marching cubes of the smoothed "
                                       "density) or as balls")
    shadows: bool = Field(default=True, description="soft shadows of particles and meshes on the floors "
                                                     "(software renderer)")
    aa: Literal[1, 2, 3, 4] = Field(default=1, description="supersampling: render aa x aa samples per pixel and "
                                                           "average them (software renderer)")
    motion_blur: bool = Field(default=False, description="draw each ball with a soft tail from x - v/(2 fps) to x")
    trails: Int = Field(default=0, ge=0, le=1000, description="draw each living particle's last N movie frames as fading lines")
    color_by: Literal["speed", "age", "height", "temperature"] | None = Field(
        default=None, description="colour the particles by a quantity through `colormap` (default: their own colours)")
    colormap: str = Field(default="viridis", description="a matplotlib colormap name, for color_by")
    color_range: tuple[Real, Real] | None = Field(
        default=None, description="[lo, hi] of color_by in its units; default: from the first frames, then fixed")
    hud: bool = Field(default=False, description="draw the simulated time and a scale bar onto the frames")
    vectors: VectorsSpec | None = Field(default=None, description="velocity or force arrows on a few particles")

    def frame_steps(self, dt: float) -> int:
        """Steps per video frame at step dt [s]: steps_per_frame, else round(1 / (fps · dt)), at least 1."""
        return self.steps_per_frame or max(1, round(1.0 / (self.fps * dt)))

    @field_validator("colormap")
    @classmethod
    def _known_colormap(cls, name: str) -> str:
        import matplotlib

        if name not in matplotlib.colormaps:
            raise ValueError(f"unknown matplotlib colormap {name!r} (e.g. viridis, magma, plasma, cividis, inferno)")
        return name

    @field_validator("color_range")
    @classmethod
    def _increasing(cls, value):
        if value is not None and not value[0] < value[1]:
            raise ValueError(f"must be [lo, hi] with lo < hi, got {list(value)}")
        return value

    @field_validator("camera", mode="wrap")
    @classmethod
    def _table_or_name(cls, value, handler):
        """A table is validated as CameraSpec itself, so its errors name its keys (render.camera.lookat)."""
        if isinstance(value, dict):
            value = CameraSpec.model_validate(value)
        elif not (value is None or isinstance(value, CameraSpec) or value in ("follow", "orbit")):
            raise ValueError(f'must be "follow", "orbit" or a table {{ position = [x, y, z], ... }}, got {value!r}')
        return handler(value)


class Scene(Strict):
    """A whole scene. Build it in code with the `add_*` methods or load a file.

    Forces and colliders are `TypedSpec` entries whose parameters are checked
    against the registered class (see `forces.FORCES`, `collisions.COLLIDERS`).
    """

    simulation: SimulationSpec = Field(description="time step, duration, integrator, precision")
    particles: list[ParticleGroup] = Field(default_factory=list, description="groups of particles")
    forces: list[TypedSpec] = Field(default_factory=list, description="unary, n-ary and spatial forces, by type")
    springs: list[SpringSet] = Field(default_factory=list, description="damped springs between particles")
    colliders: list[TypedSpec] = Field(default_factory=list, description="planes, spheres, boxes, by type")
    cloth: list[ClothSpec] = Field(default_factory=list, description="rectangular cloths")
    rope: list[RopeSpec] = Field(default_factory=list, description="ropes")
    soft_body: list[SoftBodySpec] = Field(default_factory=list, description="lattice or tetrahedralised soft bodies")
    fluid: list[FluidSpec] = Field(default_factory=list, description="water (PBF or DFSPH)")
    flock: list[FlockSpec] = Field(default_factory=list, description="boids and crowds")
    emitters: list[EmitterSpec] = Field(default_factory=list, description="particle sources with pools")
    thermostats: list[ThermostatSpec] = Field(default_factory=list, description="temperature control after each step")
    output: OutputSpec = Field(default_factory=OutputSpec, description="trajectory, video, frames")
    render: RenderSpec = Field(default_factory=RenderSpec, description="how frames are drawn")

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

    def add_cloth(self, **spec) -> "Scene":
        """A `[[cloth]]` entry: resolution = [nx, ny], spacing, origin, plane, stretch = {ks, kd}, ..."""
        return self._append("cloth", spec)

    def add_rope(self, **spec) -> "Scene":
        """A `[[rope]]` entry: start, end, segments, length, stretch = {ks, kd}, pinned, ..."""
        return self._append("rope", spec)

    def add_soft_body(self, **spec) -> "Scene":
        """A `[[soft_body]]` entry: shape = "box" | "sphere" (a lattice) or mesh = "file.obj", stiffness, ..."""
        return self._append("soft_body", spec)

    def add_fluid(self, **spec) -> "Scene":
        """A `[[fluid]]` entry: box = [[lo], [hi]] or mesh = "file.obj", spacing, density, method, viscosity, ..."""
        return self._append("fluid", spec)

    def add_flock(self, **spec) -> "Scene":
        """A `[[flock]]` entry: count, box, speed, separation / alignment / cohesion = {weight, radius}, ..."""
        return self._append("flock", spec)

    def add_emitter(self, **spec) -> "Scene":
        """An `[[emitters]]` entry: capacity, rate, bursts, position, direction, shape, lifespan, speed, ..."""
        return self._append("emitters", spec)

    def _append(self, key: str, entry: dict) -> "Scene":
        data = self.model_dump(exclude_none=True)
        data[key].append(entry)
        new = validated(type(self), data)
        for name in type(self).model_fields:
            object.__setattr__(self, name, getattr(new, name))
        _typed_cache(self).update(_typed_cache(new))  # validated just now: not again
        return self

    def copied(self, update: dict | None = None, deep: bool = False) -> "Scene":
        """model_copy (of `update`d fields; `deep`: of everything) that keeps the entries'
        validated parameters (typed_params) with the copy instead of validating them again."""
        new = self.model_copy(update=update, deep=deep)
        _typed_cache(new).update(_typed_cache(self))
        return new

    # -- derived facts --------------------------------------------------------
    def record_every(self) -> int:
        """Steps between recorded frames: [output] every, else one frame per video frame (RenderSpec.frame_steps)."""
        if self.output.every is not None:
            return self.output.every
        return self.render.frame_steps(self.simulation.dt)

    @property
    def particle_count(self) -> int:
        """Particle slots: the groups, then every cloth, rope and soft body, then every fluid, then every
        flock, then every emitter's pool (that order)."""
        return (sum(g.size for g in self.particles) + sum(spec.particle_count for _, _, spec in mesh_specs(self))
                + sum(f.particle_count for f in self.fluid) + sum(f.count for f in self.flock) + sum(e.capacity for e in self.emitters))

    def typed_params(self, key: str):
        """(class, validated Params) for each force ("forces") or collider ("colliders") entry,
        validated once for the entries as they are now (kept until an entry changes)."""
        entries = getattr(self, key)
        stamp = tuple(entry.model_dump_json() for entry in entries)
        kept = _typed_cache(self).get(key)
        if kept is None or kept[0] != stamp:
            registry = _registry(key)
            params = [entry_params(registry, entry, (key, k)) for k, entry in enumerate(entries)]  # SceneError if bad
            rows = [(registry[entry.type], p) for entry, p in zip(entries, params)]
            kept = _typed_cache(self)[key] = (stamp, rows)
        return kept[1]

    @model_validator(mode="after")
    def _cross_checks(self):
        self.typed_params("forces")
        self.typed_params("colliders")
        self._check_sizes()
        self._check_positions()
        self._check_lattices()
        self._check_emitters()
        self._check_flocks()
        if self.output.unwrapped and (self.simulation.box is None or not any(self.simulation.box.periodic)):
            raise SceneError(("output", "unwrapped"), "needs a periodic [simulation] box (only there do "
                                                      "positions wrap)")
        n = self.particle_count
        first_seen, repeats = {}, []
        for s, springs in enumerate(self.springs):
            for p, pair in enumerate(springs.pairs):
                for index in pair:
                    if not 0 <= index < n:
                        raise SceneError(("springs", s, "pairs", p), f"particle index {index} out of range (scene has {n} particles)")
                if pair[0] == pair[1]:
                    raise SceneError(("springs", s, "pairs", p), f"a spring needs two different particles, got {list(pair)}")
                key = (min(pair), max(pair))
                if key in first_seen:
                    repeats.append((s, p, key))
                else:
                    first_seen[key] = (s, p)
        if repeats:
            s, p, key = repeats[0]
            s0, p0 = first_seen[key]
            more = f" ({len(repeats) - 1} more repeated pairs)" if len(repeats) > 1 else ""
            message = f"spring {list(key)} repeats springs.{s0}.pairs.{p0}; both act, adding their forces{more}"
            warnings.warn(SceneWarning(("springs", s, "pairs", p), message), stacklevel=2)
        return self

    def _check_sizes(self) -> None:
        """Global particle indices are 32-bit: at most 2**31 − 1 particles in all."""
        total = sum(e.capacity for e in self.emitters)
        if total > I32_MAX:
            raise SceneError(("emitters",), f"{total} slots in all, more than 2**31 - 1 = {I32_MAX} "
                                            "(particle indices are 32-bit integers)")
        for g, group in enumerate(self.particles):
            total += group.size
            if total > I32_MAX:
                key = "count" if group.count is not None else "position"
                raise SceneError(("particles", g, key), f"{total} particles in all, more than 2**31 - 1 = {I32_MAX} "
                                                       "(particle indices are 32-bit integers)")
        for k, spec in enumerate(self.fluid):
            total += spec.particle_count
            if total > I32_MAX:
                raise SceneError(("fluid", k, "spacing"), f"{total} particles in all, more than 2**31 - 1 = {I32_MAX} "
                                                         "(particle indices are 32-bit integers)")
        for k, spec in enumerate(self.flock):
            total += spec.count
            if total > I32_MAX:
                raise SceneError(("flock", k, "count"), f"{total} particles in all, more than 2**31 - 1 = {I32_MAX} "
                                                       "(particle indices are 32-bit integers)")
        for key, k, spec in mesh_specs(self):
            estimate = spec.size_estimate()  # counting a huge lattice would take as long as building it
            total += spec.particle_count if estimate <= 2 * I32_MAX else estimate
            if total > I32_MAX:
                count = str(total) if isinstance(total, int) else f"about {total:.3g}"
                raise SceneError((key, k, spec.size_key), f"{count} particles in all, more than 2**31 - 1 = {I32_MAX} "
                                                          "(particle indices are 32-bit integers)")

    def _check_emitters(self) -> None:
        """Collision rules name existing colliders; emitters start within position_limit."""
        limit = self.simulation.position_limit
        for k, spec in enumerate(self.emitters):
            if spec.fluid is not None and spec.fluid >= len(self.fluid):
                raise SceneError(("emitters", k, "fluid"), f"no fluid {spec.fluid} (the scene has {len(self.fluid)})")
            for r, rule in enumerate(spec.on_collision):
                if rule.collider is not None and rule.collider >= len(self.colliders):
                    raise SceneError(("emitters", k, "on_collision", r, "collider"),
                                     f"no collider {rule.collider} (the scene has {len(self.colliders)})")
            points = [spec.position] + [row[1:] for row in spec.keyframes]
            if np.abs(np.asarray(points, dtype=np.float64)).max() > limit:
                key = "keyframes" if spec.keyframes else "position"
                raise SceneError(("emitters", k, key), f"beyond simulation.position_limit = {limit:g} m")

    def _check_flocks(self) -> None:
        """Flocks and fluids start within position_limit; a leader is an existing slot."""
        limit, n = self.simulation.position_limit, self.particle_count
        for k, spec in enumerate(self.fluid):
            where = "box" if spec.box is not None else "center"
            if np.abs(np.asarray(spec.box if spec.box is not None else spec.center, dtype=np.float64)).max() > limit:
                raise SceneError(("fluid", k, where), f"beyond simulation.position_limit = {limit:g} m")
        for k, spec in enumerate(self.flock):
            if np.abs(np.asarray(spec.box, dtype=np.float64)).max() > limit:
                raise SceneError(("flock", k, "box"), f"beyond simulation.position_limit = {limit:g} m")
            if spec.follow is not None and spec.follow.particle >= n:
                raise SceneError(("flock", k, "follow", "particle"),
                                 f"no particle {spec.follow.particle} (the scene has {n})")

    def lattice_origin(self, group) -> tuple:
        """Where a group's lattice starts: its origin, else the box's lo corner, else 0."""
        box = self.simulation.box
        if group.lattice.origin is not None:
            return group.lattice.origin
        return box.lo if box is not None else (0.0, 0.0, 0.0)

    def _check_lattices(self) -> None:
        """A lattice lies inside the simulation box (its cells from the origin up to origin + a · cells)
        and within position_limit."""
        box, limit = self.simulation.box, self.simulation.position_limit
        for g, group in enumerate(self.particles):
            if group.lattice is None:
                continue
            lo = np.asarray(self.lattice_origin(group), dtype=np.float64)
            hi = lo + group.lattice.edge * np.asarray(group.lattice.cells, dtype=np.float64)
            if np.abs(np.concatenate([lo, hi])).max() > limit:
                raise SceneError(("particles", g, "lattice"), f"reaches {np.abs(np.concatenate([lo, hi])).max():g} m, "
                                                              f"beyond simulation.position_limit = {limit:g} m")
            if box is None:
                continue
            size = np.subtract(box.hi, box.lo)
            tol = 1e-9 * np.maximum(size, 1.0)
            for c in range(3):
                if lo[c] < box.lo[c] - tol[c] or hi[c] > box.hi[c] + tol[c]:
                    raise SceneError(("particles", g, "lattice"),
                                     f"does not fit the box: along {'xyz'[c]} it spans [{lo[c]:g}, {hi[c]:g}] m, the box "
                                     f"[{box.lo[c]:g}, {box.hi[c]:g}] m (spacing {group.lattice.edge:.6g} m × "
                                     f"{group.lattice.cells[c]} cells)")

    def _check_positions(self) -> None:
        """Initial positions and box corners must lie within position_limit (which fits the precision)."""
        sim = self.simulation
        for g, group in enumerate(self.particles):
            for key in ("position", "box"):
                points = getattr(group, key)
                if points is None:
                    continue
                outside = np.argwhere(np.abs(np.asarray(points, dtype=np.float64)) > sim.position_limit)
                if len(outside):
                    k, c = (int(i) for i in outside[0])
                    value = points[k][c]
                    big = FLOAT_MAX[sim.precision]
                    why = (f"beyond the {_float_name(sim.precision)} range (±{big:.3g})" if abs(value) > big else
                           f"beyond simulation.position_limit = {sim.position_limit:g} m")
                    raise SceneError(("particles", g, key, k), f"{'xyz'[c]} = {value:g} m is {why}")
        for key, k, spec in mesh_specs(self):
            corners = spec.corners()
            outside = np.argwhere(np.abs(corners) > sim.position_limit)
            if len(outside):
                value = corners[tuple(outside[0])]
                big = FLOAT_MAX[sim.precision]
                why = (f"beyond the {_float_name(sim.precision)} range (±{big:.3g})" if abs(value) > big else
                       f"beyond simulation.position_limit = {sim.position_limit:g} m")
                where = {"cloth": "origin", "rope": "start", "soft_body": "center"}[key]
                raise SceneError((key, k, where), f"the {key.replace('_', ' ')} reaches {'xyz'[outside[0][1]]} = "
                                                  f"{value:g} m, {why}")


_TYPED: dict[int, dict] = {}
"""Scene.typed_params' results per live scene (by id; dropped with the scene), kept apart from
the model so that two scenes that compare equal stay equal"""


def _typed_cache(scene) -> dict:
    key = id(scene)
    if key not in _TYPED:
        _TYPED[key] = {}
        weakref.finalize(scene, _TYPED.pop, key, None)
    return _TYPED[key]


def _registry(key: str) -> dict:
    return FORCES if key == "forces" else COLLIDERS


def entry_params(registry: dict, entry: TypedSpec, path: tuple):
    """The validated Params of a force or collider entry at key `path` (SceneError if bad)."""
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
