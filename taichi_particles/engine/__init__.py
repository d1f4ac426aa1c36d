"""The engine: a scene built into a Model, run by a Simulation as passes over the particle
state (system.py), with forces, colliders, integrators, emitters and passes as parts."""
from .batch import BatchedSimulation
from .build import build
from .collisions import Collider, register_collider
from .forces import NaryForce, ParamsModel, UnaryForce, register_force
from .integrators import Integrator, StagedIntegrator, register_integrator
from .model import Model
from .parts import Part
from .simulation import Simulation

__all__ = ["BatchedSimulation", "Collider", "Integrator", "Model", "NaryForce", "ParamsModel", "Part", "Simulation",
           "StagedIntegrator", "UnaryForce", "build", "register_collider", "register_force", "register_integrator"]
