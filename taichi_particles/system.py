"""The particle system: derivative evaluation and the step kernels.

One step, for each integrator stage k (Witkin & Baraff's loop):

    compute_forces   n-ary forces (springs) gathered into state.f     [only if any]
    derivative       dx = v, dv = (f + Σ unary forces + contact) / m
    integrate        x, v = integrator.stage(k, i, x, v, dx, dv, dt)
    collide, age, watchdog                                          [last stage]

Everything a scene does not use is removed at compile time with
`ti.static`, so a gravity-only scene compiles to one loop doing
`v += g dt; x += v dt` plus the watchdog's compare.
"""

import numpy as np
import taichi as ti

NO_KEY = 2**62  # "no bad particle seen" for the watchdog's atomic_min keys
# Below this many particles a step costs less than a kernel launch (~70 µs on
# the CPU), so many steps run serially inside one launch instead.
SERIAL_BELOW = {"cpu": 4096}
# A checked step costs about twice a gravity-only step (the check's bit
# tests stop the loop from vectorising), so parallel runs check every
# WATCH_EVERY-th step, every step before a recorded frame, and the last step
# of each advance() call: about 1% on top of unchecked steps.
WATCH_EVERY = 100
HISTORY_VALUES = 2**18  # history buffer size (frames × particles) for serial runs


@ti.data_oriented
class ParticleSystem:
    def __init__(self, model, state, integrator, arena, arch: str = "cpu"):
        self.model, self.state, self.integrator = model, state, integrator
        self.has_springs = model.springs is not None
        self.nonfinite_key = arena.scalar(ti.i64)
        """min over (step·n + particle) with a NaN/inf in x (a bad v reaches x a step later)"""
        self.bound_key = arena.scalar(ti.i64)
        """min over (step·n + particle) with |x| beyond the position limit"""
        self.serial = model.n < SERIAL_BELOW.get(arch, 64)
        if self.serial:
            n = max(model.n, 1)
            self.history_frames = max(1, min(1024, HISTORY_VALUES // n))
            self.history_x = arena.vector(3, state.real, (self.history_frames, n))
            self.history_v = arena.vector(3, state.real, (self.history_frames, n))
            self.history_alive = arena.scalar(ti.i8, (self.history_frames, n))
            self.history_count = arena.scalar(ti.i32)

    def reset_watchdog(self):
        self.nonfinite_key[None] = NO_KEY
        self.bound_key[None] = NO_KEY

    # -- physics, per particle ------------------------------------------------
    @ti.func
    def derivative(self, i, x, v):
        """(dx, dv) = (v, f/m) for particle i at position x, velocity v."""
        s, m = self.state, self.model
        mass = m.mass(i)
        f = ti.Vector.zero(s.real, 3)
        if ti.static(self.has_springs):
            f = s.f[i]
        for force in ti.static(m.forces):
            f += force.force(i, x, v, mass)
        for collider in ti.static(m.colliders):
            f = collider.contact_force(x, v, f)
        return v, f * m.inv_mass(i)

    @ti.func
    def finish_step(self, i, x, v, dt):
        """Collision response and aging after the last stage; returns the new (x, v)."""
        s, m = self.state, self.model
        for collider in ti.static(m.colliders):
            x, v = collider.respond(x, v)
        if ti.static(m.has_lifespan):
            s.age[i] += dt
            if s.age[i] >= s.lifespan[i]:
                s.alive[i] = 0
        return x, v

    @ti.func
    def watch(self, i, x, step):
        # One integer compare per coordinate: for a float's bits with the sign
        # cleared, NaN and inf compare above every finite bound. (A bad
        # velocity shows up in x one step later.) Bit tests, not `x != x`,
        # because fast-math lets the compiler assume there are no NaNs.
        itype = ti.i64 if ti.static(self.state.real == ti.f64) else ti.i32
        abs_mask = ti.static(0x7FFFFFFFFFFFFFFF if self.state.real == ti.f64 else 0x7FFFFFFF)
        exponent = ti.static(0x7FF0000000000000 if self.state.real == ti.f64 else 0x7F800000)
        limit = ti.static(float_bits(self.model.position_limit, self.state.real))
        worst = ti.cast(0, itype)
        for c in ti.static(range(3)):
            worst = ti.max(worst, ti.bit_cast(x[c], itype) & itype(abs_mask))
        if worst > itype(limit):
            key = ti.cast(step, ti.i64) * self.model.n + i
            if worst >= itype(exponent):
                ti.atomic_min(self.nonfinite_key[None], key)
            else:
                ti.atomic_min(self.bound_key[None], key)

    # -- one step over all particles -------------------------------------------
    @ti.func
    def one_step(self, step, dt, check: ti.template()):
        s, m, integ = self.state, self.model, self.integrator
        for k in ti.static(range(integ.stages)):
            if ti.static(self.has_springs):
                for i in range(m.n):
                    s.f[i] = m.springs.force(i, s.x, s.v)
            for i in range(m.n):
                if ti.static(m.has_lifespan):
                    if s.alive[i] != 0:
                        self.particle_stage(k, i, step, dt, check)
                else:
                    self.particle_stage(k, i, step, dt, check)

    @ti.func
    def particle_stage(self, k: ti.template(), i, step, dt, check: ti.template()):
        # The particle's state stays in registers from load to store: one read
        # and one write of x and v per stage.
        s = self.state
        x, v = s.x[i], s.v[i]
        dx, dv = self.derivative(i, x, v)
        x, v = self.integrator.stage(k, i, x, v, dx, dv, dt)
        if ti.static(k == self.integrator.stages - 1):
            x, v = self.finish_step(i, x, v, dt)
            if ti.static(check):
                self.watch(i, x, step)
        s.x[i], s.v[i] = x, v

    @ti.kernel
    def step_parallel(self, step: ti.i64, dt: ti.f64, check: ti.template()):
        self.one_step(step, ti.cast(dt, self.state.real), check)

    @ti.kernel
    def steps_serial(self, first: ti.i64, count: ti.i32, every: ti.i32, h: ti.f64, substeps: ti.i32):
        """`count` steps of `substeps` substeps of length h in one launch; copies the
        state into the history buffer after every step whose number is a multiple of `every`."""
        ti.loop_config(serialize=True)
        for k in range(count):
            for _ in range(substeps):
                self.one_step(first + k, ti.cast(h, self.state.real), True)
            if every > 0 and (first + k + 1) % every == 0:
                slot = self.history_count[None]
                for i in range(self.model.n):
                    self.history_x[slot, i] = self.state.x[i]
                    self.history_v[slot, i] = self.state.v[i]
                    self.history_alive[slot, i] = self.state.alive[i]
                self.history_count[None] = slot + 1

    def snapshot(self) -> dict:
        s = self.state
        return {"x": s.x.to_numpy(), "v": s.v.to_numpy(), "alive": s.alive.to_numpy().astype(bool)}

    def advance(self, first_step: int, count: int, every: int = 0) -> list[tuple[int, dict]]:
        """Run steps first_step … first_step+count−1; return (step count, snapshot)
        for each step count that is a multiple of `every` (none when every = 0)."""
        frames = []
        if count <= 0:
            return frames
        substeps = self.model.substeps
        h = self.model.dt / substeps
        if self.serial:
            todo = count
            while todo > 0:
                # never more frames than the history buffer holds
                chunk = min(todo, every * self.history_frames - (first_step % every) if every else todo)
                self.history_count[None] = 0
                self.steps_serial(first_step, chunk, every, h, substeps)
                recorded = self.history_count[None]
                if recorded:
                    buffers = (self.history_x, self.history_v, self.history_alive)
                    xs, vs, alive = (b.to_numpy()[:recorded] for b in buffers)
                    last = (first_step + chunk) // every * every
                    for j in range(recorded):
                        frames.append((last - (recorded - 1 - j) * every,
                                       {"x": xs[j], "v": vs[j], "alive": alive[j].astype(bool)}))
                first_step += chunk
                todo -= chunk
        else:
            last = first_step + count - 1
            for k in range(first_step, last + 1):
                frame = every and (k + 1) % every == 0
                check = bool(frame or k == last or (k + 1) % WATCH_EVERY == 0)
                for sub in range(substeps):
                    self.step_parallel(k, h, check and sub == substeps - 1)
                if frame:
                    frames.append((k + 1, self.snapshot()))
        return frames

    def blow_up(self):
        """(step index, particle, "nonfinite" | "bound") of the first bad particle
        seen at a checked step, or None."""
        nonfinite, bound = self.nonfinite_key[None], self.bound_key[None]
        key = min(nonfinite, bound)
        if key == NO_KEY:
            return None
        kind = "nonfinite" if nonfinite <= bound else "bound"
        return key // self.model.n, key % self.model.n, kind


def float_bits(value: float, real) -> int:
    """The bit pattern of a float as an integer (f32 or f64)."""
    if real == ti.f64:
        return int(np.array(value, np.float64).view(np.int64))
    return int(np.array(value, np.float32).view(np.int32))
