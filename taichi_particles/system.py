"""The particle system: derivative evaluation and the step kernels.

One step, for each integrator stage k (Witkin & Baraff's loop):

    compute_forces   n-ary forces (springs) gathered into state.f     [only if any]
    derivative       dx = v, dv = (f + Σ unary forces + contact) / m
    integrate        integrator.stage(k, i, dx, dv, dt)
    collide, age, watchdog                                          [last stage]

Everything a scene does not use is removed at compile time with
`ti.static`, so a gravity-only scene compiles to one loop doing
`v += g dt; x += v dt` plus the watchdog's compare.
"""

import taichi as ti

NO_KEY = 2**62  # "no bad particle seen" for the watchdog's atomic_min keys
SERIAL_BELOW = 64  # scenes with fewer particles run many steps per kernel launch
HISTORY = 1024  # frames a serial launch can record before returning to Python


@ti.data_oriented
class ParticleSystem:
    def __init__(self, model, state, integrator):
        self.model, self.state, self.integrator = model, state, integrator
        self.has_springs = model.springs is not None
        self.nonfinite_key = ti.field(ti.i64, ())
        """min over bad (step·n + particle) with a NaN/inf in x or v"""
        self.bound_key = ti.field(ti.i64, ())
        """min over (step·n + particle) with |x| beyond the position limit"""
        self.reset_watchdog()
        self.serial = model.n < SERIAL_BELOW
        if self.serial:
            self.history_x = ti.Vector.field(3, state.real, (HISTORY, max(model.n, 1)))
            self.history_v = ti.Vector.field(3, state.real, (HISTORY, max(model.n, 1)))
            self.history_alive = ti.field(ti.i8, (HISTORY, max(model.n, 1)))
            self.history_count = ti.field(ti.i32, ())

    def reset_watchdog(self):
        self.nonfinite_key[None] = NO_KEY
        self.bound_key[None] = NO_KEY

    # -- physics, per particle ------------------------------------------------
    @ti.func
    def derivative(self, i):
        """(dx, dv) = (v, f/m) at the current state of particle i."""
        s, m = self.state, self.model
        x, v = s.x[i], s.v[i]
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
    def finish_step(self, i, step):
        """Collision response, aging and the watchdog after the last stage."""
        s, m = self.state, self.model
        if ti.static(len(m.colliders) > 0):
            x, v = s.x[i], s.v[i]
            for collider in ti.static(m.colliders):
                x, v = collider.respond(x, v)
            s.x[i], s.v[i] = x, v
        if ti.static(m.has_lifespan):
            s.age[i] += m.dt[None]
            if s.age[i] >= s.lifespan[i]:
                s.alive[i] = 0
        self.watch(i, step)

    @ti.func
    def watch(self, i, step):
        # Bit tests, not `x != x`: fast-math lets the compiler assume no NaNs.
        x, v = self.state.x[i], self.state.v[i]
        bad = False
        for c in ti.static(range(3)):
            bad = bad or self.not_finite(x[c]) or self.not_finite(v[c])
        key = ti.cast(step, ti.i64) * self.model.n + i
        if bad:
            ti.atomic_min(self.nonfinite_key[None], key)
        elif ti.abs(x).max() > self.model.position_limit[None]:
            ti.atomic_min(self.bound_key[None], key)

    @ti.func
    def not_finite(self, value):
        """True for NaN or ±inf: all exponent bits set."""
        bad = False
        if ti.static(self.state.real == ti.f64):
            bad = (ti.bit_cast(value, ti.i64) & ti.i64(0x7FF0000000000000)) == ti.i64(0x7FF0000000000000)
        else:
            bad = (ti.bit_cast(value, ti.i32) & 0x7F800000) == 0x7F800000
        return bad

    # -- one step over all particles -------------------------------------------
    @ti.func
    def one_step(self, step):
        s, m, integ = self.state, self.model, self.integrator
        for k in ti.static(range(integ.stages)):
            if ti.static(self.has_springs):
                for i in range(m.n):
                    s.f[i] = m.springs.force(i, s.x, s.v)
            for i in range(m.n):
                active = True
                if ti.static(m.has_lifespan):
                    active = s.alive[i] != 0
                if active:
                    dx, dv = self.derivative(i)
                    integ.stage(k, i, dx, dv, m.dt[None])
                    if ti.static(k == integ.stages - 1):
                        self.finish_step(i, step)

    @ti.kernel
    def step_parallel(self, step: ti.i64):
        self.one_step(step)

    @ti.kernel
    def steps_serial(self, first: ti.i64, count: ti.i32, every: ti.i32):
        """`count` steps in one launch; copies the state into the history
        buffer after every step whose number is a multiple of `every`."""
        ti.loop_config(serialize=True)
        for k in range(count):
            self.one_step(first + k)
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
        if self.serial:
            todo = count
            while todo > 0:
                # never more frames than the history buffer holds
                chunk = min(todo, every * HISTORY - (first_step % every) if every else todo)
                self.history_count[None] = 0
                self.steps_serial(first_step, chunk, every)
                recorded = self.history_count[None]
                if recorded:
                    xs, vs, alive = (h.to_numpy()[:recorded] for h in (self.history_x, self.history_v, self.history_alive))
                    last = (first_step + chunk) // every * every
                    for j in range(recorded):
                        frames.append((last - (recorded - 1 - j) * every,
                                       {"x": xs[j], "v": vs[j], "alive": alive[j].astype(bool)}))
                first_step += chunk
                todo -= chunk
        else:
            for k in range(first_step, first_step + count):
                self.step_parallel(k)
                if every and (k + 1) % every == 0:
                    frames.append((k + 1, self.snapshot()))
        return frames

    def blow_up(self):
        """(step, particle, kind) of the first bad particle seen, or None."""
        nonfinite, bound = self.nonfinite_key[None], self.bound_key[None]
        key = min(nonfinite, bound)
        if key == NO_KEY:
            return None
        kind = "is not finite (NaN or inf)" if nonfinite <= bound else "left the position limit"
        return key // self.model.n, key % self.model.n, kind
