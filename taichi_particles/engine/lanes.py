"""3-vectors kept in four lanes, (x, y, z, 0), where a hot loop runs on them (the springs' sweep,
forces/springs.py): on these CPUs one 4-lane load, subtraction or store does what a 3-vector
takes two or three instructions for (Taichi's 3-vectors compile to a 2-lane and a 1-lane part)."""
import taichi as ti


@ti.func
def widen(u):
    """(u0, u1, u2) as (u0, u1, u2, 0), in u's dtype."""
    return ti.Vector([u[0], u[1], u[2], ti.cast(0, u.element_type())])


@ti.func
def narrow(u):
    """(u0, u1, u2, u3) as (u0, u1, u2)."""
    return ti.Vector([u[0], u[1], u[2]])
