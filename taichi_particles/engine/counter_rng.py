"""Counter-based random numbers: every draw is a hash of (key, slot, tick, draw index).
(The birth's hash of (key, slot, tick) is taken once, then one more round per draw.)

key mixes the scene's seed, the emitter's seed and the emitter's index (once, on
the host); slot is the pool slot a particle is born into, tick the substep of its
birth, draw which of its random numbers. Nothing is carried from draw to draw, so
the numbers do not depend on the order or the thread a birth is computed on: the
same seed gives the same run however it is split or parallelised.

The mixer is Chris Wellons' "lowbias32" integer hash (a bijection of 32-bit words
with low bias, found by search); chaining it over the inputs gives a 32-bit word
whose top 24 bits make a uniform number in [0, 1).
"""
import taichi as ti

MASK32 = 0xFFFFFFFF
GOLDEN = 0x9E3779B9  # 2^32 / φ: spreads consecutive draw indices over the word


def mix32_host(h: int) -> int:
    """lowbias32 on the host (Python ints), the same bits as `mix32`."""
    h &= MASK32
    h ^= h >> 16
    h = (h * 0x7FEB352D) & MASK32
    h ^= h >> 15
    h = (h * 0x846CA68B) & MASK32
    h ^= h >> 16
    return h


def emitter_key(scene_seed: int, emitter_seed: int, index: int) -> int:
    """The 32-bit key of an emitter's draws, from both seeds (64-bit scene seed) and its index."""
    h = mix32_host(scene_seed & MASK32)
    h = mix32_host(h ^ (scene_seed >> 32))
    h = mix32_host(h ^ emitter_seed)
    return mix32_host(h ^ (index * GOLDEN & MASK32))


@ti.func
def mix32(h):
    h ^= h >> 16
    h *= ti.u32(0x7FEB352D)
    h ^= h >> 15
    h *= ti.u32(0x846CA68B)
    h ^= h >> 16
    return h


@ti.func
def birth_hash(key: ti.template(), slot, tick):
    """The 32-bit hash of one birth: (key, slot, tick) chained through `mix32`."""
    h = mix32(ti.u32(key) ^ ti.cast(slot, ti.u32))
    h = mix32(h ^ ti.cast(tick & ti.i64(MASK32), ti.u32))
    return mix32(h ^ ti.cast(tick >> 32, ti.u32))


@ti.func
def uniform(birth, draw: ti.template(), real: ti.template()):
    """Uniform number `draw` in [0, 1) (24 random bits) of the birth whose hash is `birth`, of
    float type `real` (f32 or f64: 24 bits are exact in both, so both give the same number)."""
    h = mix32(birth + ti.u32(draw * GOLDEN & MASK32))
    return ti.cast(h >> 8, real) * (1.0 / 16777216.0)
