"""An emitter: a pool of `capacity` slots (global slots offset … offset + capacity − 1)
and the passes that give birth into it and age what lives there.

Each substep [t0, t1) (the device clock, clock.py):

1. **Plan** (serial, one thread; cheap: it only picks slots). Rate emission is
   exact: the particles emitted by time t number ⌊rate·(t − start)⌋ (from the
   last live change of rate: base_count + ⌊rate·(t − base_time)⌋; the floor allows for the
   few ulps the float64 times are off, TIME_SLACK), and the n-th
   is born at τ = start + n/rate, so births spread along the substep and a fast
   emitter leaves no gaps. Bursts fire at time + c·interval, c < cycles. The pool keeps its
   living particles packed at its low end: slots 0 … high − 1 (`high`, the high-water mark)
   hold every living particle and the free slots among them, and a bit set (`free_bits`,
   one bit per slot) marks those free slots. A birth takes the lowest free slot, or, when
   none is free, slot `high` (raising the mark); after the births the mark comes down over
   the free slots at its top. Deaths (aging, collision rules) set their slot's bit with an
   atomic or, so the set, and with it every slot a birth takes, is the same whatever the
   threads and their order. When no slot is free and high = capacity the pool is full:
   `drop_new` drops the birth, `kill_oldest` kills the particle at a kill cursor that goes
   round the pool in slot order (skipping this substep's births) and reuses its slot (the
   oldest particle when the pool filled in order and all share a lifespan), `error` drops
   it and the run stops at the end of the chunk (PoolOverflow). The step's per-particle
   loops stop at the last emitter's offset + high (system.py `live_end`): every slot above
   it is dead.
2. **Birth** (parallel over this substep's births): every random number is
   `uniform(birth_hash(key, slot, tick), draw, type)` (random.py), so the result does not depend on
   threads or on how the run is split. A particle born at τ starts at the
   emitter's position at τ plus its shape's offset, moved back by v·(τ − t0), so
   after the step it is where it would be had it been born exactly at τ; it dies at
   τ + lifespan (its `death` time, float64: aging.py compares it with the clock, and
   derives the age, lifespan − (death − t), when a frame is taken).
3. **Over life**, with life = age / lifespan: colour = color_over_life(life) (or
   the colour of the temperature, color_over_temperature(T)), radius = size ·
   size_over_life(life), opacity = opacity · opacity_over_life(life). These are
   looks: they are computed for the living slots when a frame is taken (`looks`,
   before a frame is copied off the device), not every step, so a run pays for
   them per frame. What the physics reads is kept every step in the fused
   per-particle loop after aging: temperature T ← T exp(−cooling h) (buoyancy),
   and the radius over life when the scene has colliders.
4. **Collisions**: with `on_collision` rules, a collision with a collider that
   has a rule (a reflection of the normal velocity) counts a hit, multiplies the
   lifespan by (1 − life_loss) (the death time comes forward by as much: the birth
   time stays) and kills the particle at the kill_after-th hit.

Every number of the spec is in one float64 field (`values`), so `set_param`
changes it without recompiling; the layout (which numbers, how many stops) is
compiled in.
"""


import numpy as np
import taichi as ti

from ...errors import ParameterError, SimulationBlowUp
from ...registry import register_scene_part
from ..parts import Part, PartSpec
from ...scene.emitters import EmitterSpec, as_range
from ..passes.aging import age_now
from ..record import declare
from .curves import curve
from ..counter_rng import birth_hash, emitter_key, uniform
from .shapes import EMITTER_SHAPES, ShapeValues, basis, in_cone

declare("hits", 1, "i8", 0, "never", "collisions counted by an emitter's on_collision rules")

OVERFLOW = {"drop_new": 0, "kill_oldest": 1, "error": 2}
TAKEN = 2
"""`alive` of a slot taken for a birth in this substep's plan, until the birth pass makes it 1"""
CURVES = {"color_over_life": 3, "size_over_life": 1, "opacity_over_life": 1, "color_over_temperature": 3}
"""over-life curves and the width of their values"""
STRUCTURAL = ("effect", "capacity", "overflow", "blend", "seed", "on_collision")
"""keys that set what is compiled (set_param refuses them: build a new Simulation)"""
TIME_SLACK = 8 * float(np.finfo(np.float64).eps)
"""the rate count's floor is taken of rate·(t − begin) + rate·TIME_SLACK·(|t| + |begin|): the rounding of
the float64 times (a few ulps each), so a count that is whole in exact arithmetic is not lost to it"""


class PoolOverflow(SimulationBlowUp):
    """An emitter with overflow = "error" had no free slot: the run stops."""

    def __init__(self, step: int, where: str, capacity: int, t: float):
        Exception.__init__(self, f"{where}: the pool of {capacity:,} slots was full at t = {t:.4g} s (step {step}) "
                                 f"and overflow = \"error\": raise capacity, lower rate or lifespan, or choose "
                                 f"overflow = \"drop_new\" or \"kill_oldest\"")
        self.step, self.particle = step, -1


def flatten(spec: EmitterSpec) -> tuple[dict, np.ndarray]:
    """Every number of the spec in a fixed order: ({name: (offset, width)}, values (L,) float64).
    Angles go in as radians and direction normalised; a constant start value c as (c, c)."""
    rows: list[tuple[str, list]] = []

    def add(name, values):
        rows.append((name, [float(v) for v in np.ravel(np.asarray(values, dtype=np.float64))]))

    add("rate", spec.rate)
    add("start", spec.start)
    add("stop", spec.stop_time)
    add("position", spec.position)
    add("direction", np.asarray(spec.direction) / np.linalg.norm(spec.direction))
    add("velocity", spec.velocity)
    add("inherit_velocity", spec.inherit_velocity)
    for name in ("lifespan", "speed", "size", "mass", "color"):
        add(name, as_range(getattr(spec, name)))
    add("spread", np.radians(as_range(spec.spread)))
    add("temperature", as_range(spec.temperature) if spec.temperature is not None else (0.0, 0.0))
    add("cooling", spec.cooling)
    add("opacity", spec.opacity)
    for name, value in spec.shape.model_dump(exclude={"type"}).items():  # the shape's own keys, "shape.NAME"
        add("shape." + name, value)
    add("bursts", [[b.time, b.count, b.cycles, b.interval] for b in spec.bursts] or [0.0])
    add("keyframes", spec.keyframes or [0.0])
    for name in CURVES:
        add(name, getattr(spec, name) or [0.0])
    add("rules", [[r.kill_after, r.life_loss] for r in spec.on_collision] or [0.0])
    layout, values, at = {}, [], 0
    for name, numbers in rows:
        layout[name] = (at, len(numbers))
        values += numbers
        at += len(numbers)
    return layout, np.asarray(values, dtype=np.float64)


def structure(spec: EmitterSpec) -> tuple:
    """What the compiled passes depend on besides the numbers."""
    return (spec.capacity, spec.overflow, spec.blend, spec.seed, spec.shape.type,
            len(spec.bursts), len(spec.keyframes), spec.temperature is not None,
            tuple(None if getattr(spec, c) is None else len(getattr(spec, c)) for c in CURVES),
            tuple(r.collider for r in spec.on_collision))


@register_scene_part(40)
@ti.data_oriented
class Emitter(Part):
    """The pool and passes of `scene.emitters[index]`, whose first slot is global slot `offset`;
    `collides`: the scene has colliders (then a size over life is physics, kept every step);
    `frozen`: a run nothing tunes (Simulation(tunable=False): set_param refuses)."""

    uses_clock = True
    is_pool = True
    type_name = "emitter"

    @classmethod
    def from_scene(cls, model) -> list[PartSpec]:
        """One part per [[emitters]] entry."""
        scene = model.scene
        return [PartSpec(cls, spec, {"index": k, "offset": offset, "seed": scene.simulation.seed,
                                     "collides": bool(scene.colliders)}, ("emitters", k))
                for k, (spec, offset) in enumerate(zip(scene.emitters, model.emitter_offsets))]

    @classmethod
    def make(cls, spec: PartSpec, making) -> "Emitter":
        d = spec.data
        return cls(d["index"], spec.params, d["offset"], d["seed"], making.arena, collides=d["collides"],
                   frozen=not making.tunable)

    def offers(self, hook: str) -> bool:
        """The per-particle pass only for temperatures or a physical size, looks only when
        something changes over life, hits only with collision rules."""
        return {"after_step": self.over_life, "looks": self.has_looks,
                "on_hit": bool(self.rules)}.get(hook, super().offers(hook))

    def __init__(self, index: int, spec: EmitterSpec, offset: int, scene_seed: int, arena, collides: bool = False,
                 frozen: bool = False):
        self.index, self.offset, self.capacity = index, offset, spec.capacity
        self.params = spec
        """the validated spec (set_param replaces it)"""
        self.layout, values = flatten(spec)
        self.values = arena.scalar(ti.f64, len(values))
        self.key = emitter_key(scene_seed, spec.seed, index)
        self.overflow = OVERFLOW[spec.overflow]
        self.shape = EMITTER_SHAPES[spec.shape.type]()
        """the shape's sampler (engine/emitters/shapes/); its numbers are in `values` as shape.NAME"""
        self.shape_f32, self.shape_f64 = (ShapeValues(self, real) for real in (ti.f32, ti.f64))
        """the shape's numbers as its sampler reads them, in an f32 or an f64 scene"""
        self.bursts, self.keyframes = len(spec.bursts), len(spec.keyframes)
        self.stops = {name: len(getattr(spec, name) or ()) for name in CURVES}
        self.hot = spec.temperature is not None
        self.translucent = spec.blend != "opaque"
        self.rules = [r.collider for r in spec.on_collision]
        i64, i32, f64 = ti.i64, ti.i32, ti.f64
        self.emitted, self.base_count, self.born, self.dropped = (arena.scalar(i64) for _ in range(4))
        """rate births so far; the count at the last change of rate; births; births dropped or killed early"""
        self.first_full = arena.scalar(i64)
        """tick of the first birth that found the pool full, −1 if none"""
        self.base_time = arena.scalar(f64)
        self.cursor, self.births = arena.scalar(i32), arena.scalar(i32)
        """kill_oldest's kill cursor (a slot); this substep's births"""
        self.high, self.lowest = arena.scalar(i32), arena.scalar(i32)
        """the high-water mark (every living slot is below it); in the plan, the lowest word of free_bits that
        may be non-zero (0 at its start: deaths leave it alone, an atomic min on one number from both threads
        would cost more than the plan's one pass over the words)"""
        self.free_bits = arena.scalar(ti.u64, (self.capacity + 63) // 64)
        """bit s % 64 of word s // 64: slot s (below high) is free"""
        self.birth_slot = arena.scalar(i32, self.capacity)
        self.birth_time = arena.scalar(f64, self.capacity)
        self.size0 = arena.scalar(ti.f32, self.capacity) if self.stops["size_over_life"] else None
        self.opacity0 = arena.scalar(ti.f32, self.capacity) if self.stops["opacity_over_life"] else None
        self.scales_size, self.fades = self.size0 is not None, self.opacity0 is not None
        self.physical_size = self.scales_size and collides
        """the radius over life is physics (colliders read it), updated every step"""
        self.over_life = self.hot or self.physical_size
        """an after-step pass is needed (temperature, or a radius colliders read)"""
        self.has_looks = bool(self.stops["color_over_life"] or self.stops["color_over_temperature"] or self.fades
                              or (self.scales_size and not self.physical_size))
        """colours, opacity (or sizes) over life are computed when a frame is taken"""
        lo, hi = as_range(spec.mass)
        self.fixed_mass = frozen and lo == hi
        """every particle has the one mass the pool's slots start with (build.initial_values) and nothing can
        change it: births leave mass and inv_mass alone, which are then the scene's constants when every
        other slot has that mass too (the step loads neither, as in a core scene)"""
        self.writes = ("x", "v", "alive", "death", "lifespan", "color", "radius") + \
                      (() if self.fixed_mass else ("mass", "inv_mass")) + \
                      (("opacity",) if self.translucent else ()) + (("temperature",) if self.hot else ()) + \
                      (("hits",) if self.rules else ())

    # -- host side -------------------------------------------------------------------
    def upload(self) -> None:
        self.values.from_numpy(flatten(self.params)[1])

    def reset(self) -> None:
        for counter in (self.emitted, self.base_count, self.born, self.dropped, self.cursor, self.births, self.high,
                        self.lowest):
            counter[None] = 0
        self.free_bits.fill(0)
        self.base_time[None] = 0.0
        self.first_full[None] = -1

    def set(self, name: str, value) -> None:
        """Change one key of the spec (validated like the scene file; no recompile)."""
        if name in STRUCTURAL:
            raise ParameterError((name,), f"{name} sets the compiled pool: build a new Simulation to change it")
        data = self.params.model_dump(exclude_none=True)
        data[name] = value
        new = EmitterSpec.model_validate(data)  # a ValidationError names the key (Simulation.set_param)
        if structure(new) != structure(self.params):
            raise ParameterError((name,), "this change alters the compiled pass (shape type, number of stops, "
                                          "bursts or keyframes, or temperatures on/off): build a new Simulation")
        if name in ("rate", "start", "stop"):
            # keep what was emitted so far; count from now on with the new numbers
            self.base_count[None] = self.emitted[None]
            self.base_time[None] = self.clock.t1[None]
        self.params = new
        self.upload()

    def tunable_rows(self, prefix: str) -> list[tuple[str, float]]:
        """(path, value) for the numbers a slider can move: scalars, and each end of a range."""
        rows = []
        for name, value in self.params.model_dump(exclude_none=True).items():
            if name in STRUCTURAL or isinstance(value, (str, bool, dict)) or value is None:
                continue
            if isinstance(value, (int, float)):
                rows.append((f"{prefix}.{name}", float(value)))
            elif isinstance(value, (list, tuple)) and len(value) in (2, 3) and all(isinstance(c, (int, float)) for c in value):
                rows += [(f"{prefix}.{name}.{c}", float(x)) for c, x in enumerate(value)]
        return rows

    def counts(self) -> dict:
        """{"born", "dropped", "first_full"}: births so far, births dropped (or, with kill_oldest,
        particles killed early), and the substep of the first full pool (−1: never)."""
        return {"born": int(self.born[None]), "dropped": int(self.dropped[None]), "first_full": int(self.first_full[None])}

    # -- device side -----------------------------------------------------------------
    @ti.func
    def val(self, name: ti.template()):
        """The number `name` (its first, for several)."""
        return self.values[ti.static(self.layout[name][0])]

    @ti.func
    def item(self, name: ti.template(), c: ti.template()):
        """Number c of `name` (a range's hi is 1, a burst's or stop's fields follow each other)."""
        return self.values[ti.static(self.layout[name][0] + c)]

    @ti.func
    def vec(self, name: ti.template(), c: ti.template()):
        """Numbers c, c + 1, c + 2 of `name` as a 3-vector."""
        o = ti.static(self.layout[name][0] + c)
        return ti.Vector([self.values[o], self.values[o + 1], self.values[o + 2]], dt=ti.f64)

    @ti.func
    def lerp(self, name: ti.template(), u):
        """A start value: lo + u (hi − lo) of a range (scalar)."""
        lo, hi = self.item(name, 0), self.item(name, 1)
        return lo + u * (hi - lo)

    @ti.func
    def pre_step(self, system, step, h):
        t0, t1 = self.clock.t0[None], self.clock.t1[None]
        state = system.state
        ti.loop_config(serialize=True)
        for _ in range(1):
            self.plan(state, t0, t1)
        tick = self.clock.ticks[None]
        for j in range(self.births[None]):
            self.give_birth(state, j, t0, tick)

    @ti.func
    def plan(self, state, t0, t1):
        """Count this substep's births and take a slot for each (serial)."""
        self.births[None] = 0
        self.lowest[None] = 0
        rate = self.val("rate")
        if rate > 0:
            begin = ti.max(self.val("start"), self.base_time[None])
            end = ti.min(t1, self.val("stop"))
            if end > begin:
                # t1 and base_time are float64 sums of products (clock.py), each a few ulps off the
                # exact time: a count that is a whole number in exact arithmetic may come out just
                # below it (1000 × (0.6 − 0.5) = 999.99999999999977), so the floor gets that slack
                slack = rate * TIME_SLACK * (ti.abs(end) + ti.abs(begin))
                target = self.base_count[None] + ti.cast(ti.floor(rate * (end - begin) + slack), ti.i64)
                first = self.emitted[None]
                for q in range(self.room(target - first)):
                    nth = first + q - self.base_count[None] + 1  # the nth particle since base_time
                    self.place(state, ti.min(begin + ti.cast(nth, ti.f64) / rate, t1))  # (rounding)
                self.emitted[None] = target
        for b in ti.static(range(self.bursts)):
            time, count = self.item("bursts", 4 * b), ti.cast(self.item("bursts", 4 * b + 1), ti.i64)
            cycles, interval = ti.cast(self.item("bursts", 4 * b + 2), ti.i64), self.item("bursts", 4 * b + 3)
            c_lo = ti.max(ti.cast(ti.ceil((t0 - time) / interval), ti.i64), 0)
            c_hi = ti.min(ti.cast(ti.ceil((t1 - time) / interval), ti.i64), cycles)
            for c in range(ti.cast(c_lo, ti.i32), ti.cast(c_hi, ti.i32)):
                tau = time + ti.cast(c, ti.f64) * interval
                for _ in range(self.room(count)):
                    self.place(state, tau)
        self.lower_mark()

    @ti.func
    def room(self, wanted):
        """How many of `wanted` births fit in this substep's list (at most `capacity` births per
        substep); the rest are counted dropped at once. An i32 loop count."""
        fits = ti.min(wanted, ti.cast(self.capacity - self.births[None], ti.i64))
        if wanted > fits:
            self.dropped[None] += wanted - fits
            if self.first_full[None] < 0:
                self.first_full[None] = self.clock.ticks[None]
        return ti.cast(fits, ti.i32)

    @ti.func
    def place(self, state, tau):
        """Take a slot for a birth at time tau, or count it dropped (the overflow policy)."""
        slot = self.take_free()
        if slot < 0 and self.high[None] < self.capacity:
            slot = self.high[None]
            self.high[None] = slot + 1
        if slot < 0:  # the pool is full
            self.dropped[None] += 1  # dropped, or (kill_oldest) one killed early
            if self.first_full[None] < 0:
                self.first_full[None] = self.clock.ticks[None]
            if ti.static(self.overflow == OVERFLOW["kill_oldest"]):
                c = self.cursor[None]
                while state.alive[self.offset + c] == TAKEN:  # never a particle born in this substep
                    c = (c + 1) % self.capacity
                slot = c
                self.cursor[None] = (c + 1) % self.capacity
        if slot >= 0:
            state.alive[self.offset + slot] = ti.cast(TAKEN, ti.i8)  # the birth pass fills it in
            n = self.births[None]
            self.birth_slot[n] = slot
            self.birth_time[n] = tau
            self.births[None] = n + 1
            self.born[None] += 1

    @ti.func
    def take_free(self):
        """The lowest free slot below the high-water mark, taken out of the free set; −1 if none."""
        words = (self.high[None] + 63) >> 6
        w = self.lowest[None]
        while w < words and self.free_bits[w] == 0:
            w += 1
        self.lowest[None] = w
        slot = -1
        if w < words:
            bits = self.free_bits[w]
            low = bits & (~bits + ti.u64(1))  # its lowest set bit
            self.free_bits[w] = bits ^ low
            slot = w * 64 + 63 - ti.math.clz(ti.cast(low, ti.i64))
        return slot

    @ti.func
    def lower_mark(self):
        """Bring the high-water mark down over the free slots at its top (they leave the free set)."""
        going = True
        while going and self.high[None] > 0:
            s = self.high[None] - 1
            bit = ti.u64(1) << ti.cast(s & 63, ti.u64)
            if self.free_bits[s >> 6] & bit != 0:
                self.free_bits[s >> 6] ^= bit
                self.high[None] = s
            else:
                going = False

    @ti.func
    def release(self, i):
        """Slot i (global index) of this pool died: into the free set (an atomic or: deaths
        in a parallel loop set the same bits whatever their order)."""
        slot = i - self.offset
        ti.atomic_or(self.free_bits[slot >> 6], ti.u64(1) << ti.cast(slot & 63, ti.u64))

    @ti.func
    def where_at(self, tau):
        """The emitter's position [m] and velocity [m/s] at time tau: position + velocity·tau, or
        the keyframes' piecewise-linear path (held at its ends)."""
        p, pv = self.vec("position", 0) + self.vec("velocity", 0) * tau, self.vec("velocity", 0)
        if ti.static(self.keyframes > 0):
            p = self.vec("keyframes", 1)
            pv = ti.Vector.zero(ti.f64, 3)
            for k in ti.static(range(1, self.keyframes)):
                ta, tb = self.item("keyframes", 4 * (k - 1)), self.item("keyframes", 4 * k)
                pa, pb = self.vec("keyframes", 4 * (k - 1) + 1), self.vec("keyframes", 4 * k + 1)
                if tau > ta:
                    w = ti.min((tau - ta) / (tb - ta), 1.0)
                    p = pa + w * (pb - pa)
                    pv = (pb - pa) / (tb - ta) if tau < tb else ti.Vector.zero(ti.f64, 3)
        return p, pv

    @ti.func
    def give_birth(self, state, j, t0, tick):
        slot, tau = self.birth_slot[j], self.birth_time[j]
        i = self.offset + slot
        birth = birth_hash(ti.static(self.key), slot, tick)
        offset, direction = self.shape_sample(birth, state.real)
        p, pv = self.where_at(tau)
        v = self.lerp("speed", uniform(birth, 6, ti.f64)) * direction + self.val("inherit_velocity") * pv
        age = t0 - tau  # ≤ 0 (its age at t0): the step brings it to t1 − tau
        x = p + offset + v * age
        real = state.real
        state.alive[i] = ti.cast(1, ti.i8)
        state.x[i] = ti.cast(x, real)
        state.v[i] = ti.cast(v, real)
        lifespan = ti.cast(self.lerp("lifespan", uniform(birth, 7, ti.f64)), real)
        state.lifespan[i] = lifespan
        state.death[i] = tau + ti.cast(lifespan, ti.f64)
        if ti.static(not self.fixed_mass):
            mass = self.lerp("mass", uniform(birth, 8, ti.f64))
            state.mass[i] = ti.cast(mass, real)
            state.inv_mass[i] = ti.cast(1.0 / mass, real)
        size = self.lerp("size", uniform(birth, 9, ti.f64))
        state.radius[i] = ti.cast(size, ti.f32)
        u = uniform(birth, 10, ti.f64)
        state.color[i] = ti.cast(self.vec("color", 0) + u * (self.vec("color", 3) - self.vec("color", 0)), ti.f32)
        if ti.static(self.translucent):
            state.opacity[i] = ti.cast(self.val("opacity"), ti.f32)
        if ti.static(self.hot):  # T0 at τ, warmed back to t0 (the step then cools it to T0 exp(−cooling (t1 − τ)))
            t_birth = self.lerp("temperature", uniform(birth, 11, ti.f64))
            state.temperature[i] = ti.cast(t_birth * ti.exp(-self.val("cooling") * age), real)
        if ti.static(len(self.rules) > 0):
            state.hits[i] = ti.cast(0, ti.i8)
        if ti.static(self.scales_size):
            self.size0[slot] = ti.cast(size, ti.f32)
        if ti.static(self.fades):
            self.opacity0[slot] = ti.cast(self.val("opacity"), ti.f32)

    @ti.func
    def shape_sample(self, birth, real: ti.template()):
        """(offset [m], unit direction), float64, of the birth whose hash is `birth`: a point of
        the shape and its direction tilted within `spread`, computed in float type `real` (the
        scene's precision: an f32 scene stores f32 positions and velocities, so f64 sines and
        cosines buy it nothing; in f32 the bench's birth pass took 0.32 ms instead of 0.42)."""
        a = ti.cast(self.vec("direction", 0), real)
        e1, e2 = basis(a, real)
        u1, u2, u3 = uniform(birth, 0, real), uniform(birth, 1, real), uniform(birth, 2, real)
        offset, ray = ti.Vector.zero(real, 3), a
        if ti.static(real == ti.f32):
            offset, ray = self.shape.sample(self.shape_f32, real, a, e1, e2, u1, u2, u3)
        else:
            offset, ray = self.shape.sample(self.shape_f64, real, a, e1, e2, u1, u2, u3)
        r1, r2 = basis(ray, real)
        spread = ti.cast(self.lerp("spread", uniform(birth, 3, ti.f64)), real)
        direction = in_cone(ray, r1, r2, spread, uniform(birth, 4, real), uniform(birth, 5, real))
        return ti.cast(offset, ti.f64), ti.cast(direction, ti.f64)

    @ti.func
    def owns(self, i):
        return self.offset <= i and i < self.offset + self.capacity

    @ti.func
    def after_step(self, state, i, x, v, h):
        """Per step, what the physics reads: temperature T ← T exp(−cooling h) (buoyancy), and the
        radius from size_over_life when there are colliders (they keep the radius from surfaces)."""
        if ti.static(self.hot or self.physical_size):
            if self.owns(i):
                if ti.static(self.hot):
                    temperature = ti.cast(state.temperature[i], ti.f64) * ti.exp(-self.val("cooling") * ti.cast(h, ti.f64))
                    state.temperature[i] = ti.cast(temperature, state.real)
                if ti.static(self.physical_size):
                    self.update_size(state, i)
        return x, v

    @ti.func
    def looks(self, state):
        """What frames show, for every living slot, when a frame is taken (not every step: nobody
        sees the steps between): colour and opacity over life (or colour by temperature), and the
        radius when it is not already updated every step."""
        for slot in range(self.high[None]):  # every slot above the mark is dead
            i = self.offset + slot
            if state.alive[i] != 0:
                life = self.life(state, i)
                if ti.static(self.stops["color_over_life"]):
                    state.color[i] = ti.cast(self.life_curve("color_over_life", 3, life), ti.f32)
                if ti.static(self.stops["color_over_temperature"]):
                    temperature = ti.cast(state.temperature[i], ti.f64)
                    state.color[i] = ti.cast(self.life_curve("color_over_temperature", 3, temperature), ti.f32)
                if ti.static(self.scales_size and not self.physical_size):
                    self.update_size(state, i)
                if ti.static(self.fades):
                    state.opacity[i] = self.opacity0[slot] * ti.cast(self.life_curve("opacity_over_life", 1, life)[0], ti.f32)

    @ti.func
    def life(self, state, i):
        """age / lifespan of particle i now, in [0, 1] (f64)."""
        return ti.min(ti.max(age_now(state, self.clock, i) / ti.cast(state.lifespan[i], ti.f64), 0.0), 1.0)

    @ti.func
    def update_size(self, state, i):
        scale = self.life_curve("size_over_life", 1, self.life(state, i))[0]
        state.radius[i] = self.size0[i - self.offset] * ti.cast(scale, ti.f32)

    @ti.func
    def life_curve(self, name: ti.template(), width: ti.template(), t):
        return curve(self.values, ti.static(self.layout[name][0]), ti.static(self.stops[name]), width, t)

    def rule_for(self, collider: int) -> int | None:
        """Index of the on_collision rule that applies to collider k (its own, else the one for all)."""
        if collider in self.rules:
            return self.rules.index(collider)
        return self.rules.index(None) if None in self.rules else None

    def has_rule(self, collider: int) -> bool:
        return self.rule_for(collider) is not None

    @ti.func
    def on_hit(self, state, i, k: ti.template()):
        """Particle i hit collider k: count it, shorten its life, kill it at the kill_after-th hit."""
        if ti.static(self.has_rule(k)):
            if self.owns(i):
                r = ti.static(self.rule_for(k))
                hits = ti.min(ti.cast(state.hits[i], ti.i32) + 1, 127)
                state.hits[i] = ti.cast(hits, ti.i8)
                lifespan = state.lifespan[i]
                shorter = lifespan * ti.cast(1.0 - self.item("rules", 2 * r + 1), state.real)
                state.lifespan[i] = shorter
                state.death[i] -= ti.cast(lifespan, ti.f64) - ti.cast(shorter, ti.f64)  # the birth time stays
                kill_after = ti.cast(self.item("rules", 2 * r), ti.i32)
                if kill_after > 0 and hits >= kill_after:
                    state.alive[i] = ti.cast(0, ti.i8)
                    self.release(i)
