"""A Barnes–Hut tree for pair gravity (forces/gravitation.py, method = "barnes_hut"), rebuilt on
the device at every force evaluation, inside the step's kernel (no host round trip).

With m_i the masses, ε the Plummer softening, θ the opening angle, and for a node n of the tree
its mass M_n, centre of mass c_n and second moment Q_n = Σ_{j∈n} m_j (x_j − c_n)(x_j − c_n)ᵀ,
d = c_n − x_i, s² = |d|² + ε²: the force on body i is

    f_i = G m_i Σ_accepted [ d (M_n/s³ − (3/2) tr Q_n/s⁵ + (15/2) dᵀQ_n d/s⁷) − 3 Q_n d/s⁵ ]
        + G m_i Σ_j∈opened leaves, j≠i m_j (x_j − x_i)/(|x_j − x_i|² + ε²)^{3/2}

(the Taylor expansion to second order about c_n of the softened kernel 1/s itself, so the
quadrupole term is the softened one; the dipole vanishes about the centre of mass), and the
energy U = −½ Σ_i G m_i [Σ_accepted (M_n/s − ½ tr Q_n/s³ + (3/2) dᵀQ_n d/s⁵) + Σ_j m_j/√(r² + ε²)],
summed in float64.

The build, every evaluation (each line one pass over the bodies or the nodes):

1. **Keys.** The bounding box of the living bodies (min/max reductions), made a cube of edge L;
   each body's cell at 2^21 cells an axis, q = ⌊(x − corner) 2^21 / L⌋, interleaved into a
   63-bit Morton key (x's bit highest of each triple). Dead slots get the key −1, which sorts last.
2. **Sort.** An LSD radix sort of (key, slot) pairs, six passes of 11-bit digits; the
   histograms in one serial pass, each scatter serial (stable): the order is the same on every
   run. Bodies then sit in key order ((x, m) copied there, and float64 prefix sums of m, m·u and
   m·u uᵀ, u = x − corner).
3. **Tree.** Karras's (2012) binary radix tree over the m sorted living bodies: m − 1 internal
   nodes, each over a contiguous range [first, last] of bodies, built node by node in parallel
   (ties between equal keys broken by the position in the sorted order). A node's bodies share
   their keys' first p bits, so they lie in the box those bits fix (x: ⌈p/3⌉ bits, y: ⌈(p−1)/3⌉,
   z: ⌊p/3⌋): its size l = L / 2^⌊p/3⌋ (the box's longest edge) and its centre b_n.
   M_n, c_n and Q_n = S_n − M_n c_n c_nᵀ come from differences of the float64 prefix sums: no
   atomics, no summation order that depends on the threads.
4. **Opening radius.** Barnes's (1994) criterion l/(d − δ) < θ, δ = |c_n − b_n| the offset of
   the centre of mass from the box's centre: node n is accepted at distance d when
   d > r_n = l / min(θ, 1) + δ. (At θ ≤ 1 that is exactly l/θ + δ; a body inside the box has
   d ≤ (√3/2) l + δ < r_n, so a node is never accepted for one of its own bodies.)
5. **Escapes.** Each node's next node when its subtree is skipped (the right sibling of its
   lowest ancestor-or-self that is a left child; −1 after the root): the walk needs no stack.
6. **Groups.** The largest nodes of at most GROUP bodies (a body alone where its parent holds
   more): they partition the bodies, each a contiguous run in key order.

The walk, one per group (Barnes 1990), in parallel over the groups: the group's bodies are
GROUP lanes of registers (x, y, z and the sums; the compiler vectorises across them) and the
walk goes from the root: a node whose centre of mass is farther than r_n from the group's
bounding box adds its quadrupole-corrected term to every lane and goes to its escape; an opened
node of at most LEAF bodies adds its bodies' exact pair terms (a body skips itself) and goes to
its escape; any other node opens (its left child). Accepting a node against the box, not each
body, makes the criterion stricter for every lane (the error lower than one walk per body at the
same θ). Each body's sums are one thread's, in the walk's fixed order: for a given tree the
forces are the same bits on every run. A body of zero mass adds nothing (M_n, Q_n and its pair
terms are 0) and still feels the field. An internal node's data are one 16-word record (a
cache line in float32) read word by word. Cost: O(N log N) a build, O(N θ⁻³ log N) a walk.
The error against every pair as a function of θ: docs/bench/barnes_hut.md and
tests/test_barnes_hut.py (RMS relative force error 2.6e-3 at θ = 0.7 on 3000 bodies).
"""
import taichi as ti
from taichi.lang.expr import make_constant_expr

BITS = 21
"""key bits per axis (63 in all)"""
RADIX_BITS = 11
RADIX_PASSES = 6
"""the sort's digits: 6 × 11 bits cover the 64 of a key (the sign bit sorts dead slots last)"""
COUNT = False
"""diagnostics: count the walk's terms into `terms` (set before the first compile)"""
LEAF = 8
"""an opened node of at most this many bodies adds its bodies' pair terms directly"""
GROUP = 32
"""bodies at most in a group that walks the tree together (against the group's bounding box)"""


class _Int64:
    """I64[v]: an int64 constant in a kernel (a plain literal would be int32)."""

    def __getitem__(self, value: int):
        return make_constant_expr(int(value), ti.i64)


I64 = _Int64()


@ti.func
def spread(v):
    """The low 21 bits of v (i64) spread to every third bit."""
    x = v & I64[0x1FFFFF]
    x = (x | (x << 32)) & I64[0x1F00000000FFFF]
    x = (x | (x << 16)) & I64[0x1F0000FF0000FF]
    x = (x | (x << 8)) & I64[0x100F00F00F00F00F]
    x = (x | (x << 4)) & I64[0x10C30C30C30C30C3]
    x = (x | (x << 2)) & I64[0x1249249249249249]
    return x


@ti.func
def compact(v):
    """The inverse of spread: every third bit of v gathered into the low 21 bits."""
    x = v & I64[0x1249249249249249]
    x = (x ^ (x >> 2)) & I64[0x10C30C30C30C30C3]
    x = (x ^ (x >> 4)) & I64[0x100F00F00F00F00F]
    x = (x ^ (x >> 8)) & I64[0x1F0000FF0000FF]
    x = (x ^ (x >> 16)) & I64[0x1F00000000FFFF]
    x = (x ^ (x >> 32)) & I64[0x1FFFFF]
    return x


@ti.data_oriented
class BarnesHutTree:
    """The tree's fields for n slots, its build and its walks (module docstring)."""

    def __init__(self, arena, real, n: int):
        self.n, self.real = n, real
        size = max(n, 1)
        self.m = arena.scalar(ti.i32)
        """living bodies at the last build"""
        self.lo = arena.vector(3, real)
        self.hi = arena.vector(3, real)
        self.corner = arena.vector(3, ti.f64)
        self.edge = arena.scalar(ti.f64)
        """the cube the keys are cut from: corner and edge L [m]"""
        self.key_a, self.key_b = arena.scalar(ti.i64, size), arena.scalar(ti.i64, size)
        self.slot_a, self.slot_b = arena.scalar(ti.i32, size), arena.scalar(ti.i32, size)
        """keys and slots, sorted into key_a, slot_a (the b pair: the sort's other buffer)"""
        self.hist = arena.scalar(ti.i32, (RADIX_PASSES, 1 << RADIX_BITS))
        self.body = arena.vector(4, real, size)
        """(x, y, z [m], m [kg]) of the bodies in key order"""
        self.pm = arena.scalar(ti.f64, size + 1)
        self.pmx = arena.vector(3, ti.f64, size + 1)
        self.pmxx = arena.vector(6, ti.f64, size + 1)
        """prefix sums of m, m·u and m·(u uᵀ) (xx, yy, zz, xy, xz, yz) in key order, u = x − corner"""
        self.span = arena.vector(4, ti.i32, size)
        """internal node k: (first, last, left child, right child); node indices: internal
        0 … m − 2, then leaf j (body j in key order) at m − 1 + j"""
        self.parent = arena.scalar(ti.i32, 2 * size)
        self.escape = arena.scalar(ti.i32, 2 * size)
        self.node = arena.vector(16, real, size)
        """internal node k, what the walk reads in one record (a cache line in float32): its centre
        of mass c [m] (0–2), mass M [kg] (3), opening radius r_n² [m²] (4: accepted where the
        distance² > r_n²), Q = Σ m (x − c)(x − c)ᵀ [kg·m²] (5–10: xx, yy, zz, xy, xz, yz), and
        as integers (bit patterns) first (11), last (12), left child (13) and escape (14).
        NOTE: the walk reads it word by word; `data = self.node[k]` (a local 16-vector) made the
        walk 5–8× slower (Taichi copies the whole vector)"""
        self.int_type = ti.i32 if real == ti.f32 else ti.i64
        """the integer type of real's width (the records' integers are bit patterns)"""
        self.group_end = arena.scalar(ti.i32, size)
        self.terms = arena.scalar(ti.i64)
        """each group's first body: its last (−1 for the others)"""

    # -- build ----------------------------------------------------------------------------------
    @ti.func
    def build(self, state, theta):
        """The tree of the living bodies at state.x with opening angle theta."""
        real = self.real
        ti.loop_config(serialize=True)
        for _ in range(1):
            self.m[None] = 0
            self.lo[None] = ti.Vector([ti.math.inf, ti.math.inf, ti.math.inf], real)
            self.hi[None] = ti.Vector([-ti.math.inf, -ti.math.inf, -ti.math.inf], real)
            for p, d in ti.ndrange(RADIX_PASSES, 1 << RADIX_BITS):
                self.hist[p, d] = 0
        for i in range(state.n):
            if state.is_alive(i):
                ti.atomic_add(self.m[None], 1)
                ti.atomic_min(self.lo[None], state.x[i])
                ti.atomic_max(self.hi[None], state.x[i])
        ti.loop_config(serialize=True)
        for _ in range(1):
            lo = ti.cast(self.lo[None], ti.f64)
            extent = ti.cast(self.hi[None], ti.f64) - lo
            edge = ti.max(extent.max(), 1e-30) * (1 + 1.0 / 1024)
            self.edge[None] = edge
            self.corner[None] = lo - (edge - extent) * 0.5  # the cube centred on the box
        scale = ti.cast(1 << BITS, ti.f64) / self.edge[None]
        for i in range(state.n):
            key = I64[-1]
            if state.is_alive(i):
                q = ti.floor((ti.cast(state.x[i], ti.f64) - self.corner[None]) * scale)
                q = ti.min(ti.max(q, 0), (1 << BITS) - 1)
                key = (spread(ti.cast(q[0], ti.i64)) << 2) | (spread(ti.cast(q[1], ti.i64)) << 1) | spread(
                    ti.cast(q[2], ti.i64))
            self.key_a[i], self.slot_a[i] = key, i
        self.sort(state.n)
        m = self.m[None]
        for s in range(state.n):
            if s < m:
                i = self.slot_a[s]
                x = state.x[i]
                self.body[s] = ti.Vector([x[0], x[1], x[2], ti.cast(state.get("mass", i), real)])
        ti.loop_config(serialize=True)
        for _ in range(1):  # prefix sums (serial: the same bits every run)
            corner = self.corner[None]
            self.pm[0], self.pmx[0], self.pmxx[0] = 0.0, ti.Vector.zero(ti.f64, 3), ti.Vector.zero(ti.f64, 6)
            self.parent[0] = -1
            for s in range(m):
                body = ti.cast(self.body[s], ti.f64)
                w = body[3]
                self.pm[s + 1] = self.pm[s] + w
                u = ti.Vector([body[0], body[1], body[2]]) - corner
                self.pmx[s + 1] = self.pmx[s] + w * u
                self.pmxx[s + 1] = self.pmxx[s] + w * ti.Vector([u[0] * u[0], u[1] * u[1], u[2] * u[2], u[0] * u[1],
                                                                 u[0] * u[2], u[1] * u[2]])
        for k in range(state.n):
            if k < m - 1:
                self.internal_node(k, m, theta)
        for k in range(2 * state.n):
            if k < 2 * m - 1:
                self.escape[k] = self.escape_of(k, m)
        for k in range(state.n):
            if k < m - 1:
                self.node[k][14] = self.as_real(self.escape[k])
        self.mark_groups(state.n, m)

    @ti.func
    def sort(self, n):
        """key_a, slot_a sorted by key (stable LSD radix sort, serial passes)."""
        mask = (1 << RADIX_BITS) - 1
        ti.loop_config(serialize=True)
        for _ in range(1):
            for s in range(n):
                key = self.key_a[s]
                for p in ti.static(range(RADIX_PASSES)):
                    self.hist[p, ti.cast((key >> (RADIX_BITS * p)) & mask, ti.i32)] += 1
            for p in ti.static(range(RADIX_PASSES)):
                total = 0
                for d in range(1 << RADIX_BITS):
                    count = self.hist[p, d]
                    self.hist[p, d] = total
                    total += count
        for p in ti.static(range(RADIX_PASSES)):
            src_key, src_slot = ti.static((self.key_a, self.slot_a) if p % 2 == 0 else (self.key_b, self.slot_b))
            dst_key, dst_slot = ti.static((self.key_b, self.slot_b) if p % 2 == 0 else (self.key_a, self.slot_a))
            ti.loop_config(serialize=True)
            for _ in range(1):
                for s in range(n):
                    key = src_key[s]
                    d = ti.cast((key >> (RADIX_BITS * p)) & mask, ti.i32)
                    at = self.hist[p, d]
                    self.hist[p, d] = at + 1
                    dst_key[at], dst_slot[at] = key, src_slot[s]

    @ti.func
    def common(self, i, j, m):
        """Karras's δ(i, j): the bits the keys of sorted bodies i and j share (past 64 for equal
        keys: 64 + the bits i and j share); −1 for j outside 0 … m − 1."""
        r = -1
        if 0 <= j < m:
            a, b = self.key_a[i], self.key_a[j]
            if a == b:
                r = 64 + ti.math.clz(ti.cast(i ^ j, ti.i32))
            else:
                r = ti.cast(ti.math.clz(a ^ b), ti.i32)
        return r

    @ti.func
    def internal_node(self, k, m, theta):
        """Internal node k of the radix tree: its range, children (Karras 2012, fig. 4), mass,
        centre of mass and opening radius."""
        direction = 1 if self.common(k, k + 1, m) - self.common(k, k - 1, m) >= 0 else -1
        floor = self.common(k, k - direction, m)
        reach = 2
        while self.common(k, k + reach * direction, m) > floor:
            reach *= 2
        length = 0
        t = reach // 2
        while t >= 1:
            if self.common(k, k + (length + t) * direction, m) > floor:
                length += t
            t //= 2
        j = k + length * direction
        shared = self.common(k, j, m)
        split = 0
        step = length
        while step > 1:
            step = (step + 1) // 2
            if self.common(k, k + (split + step) * direction, m) > shared:
                split += step
        gamma = k + split * direction + ti.min(direction, 0)
        first, last = ti.min(k, j), ti.max(k, j)
        left = gamma if first != gamma else m - 1 + gamma
        right = gamma + 1 if last != gamma + 1 else m - 1 + gamma + 1
        self.span[k] = ti.Vector([first, last, left, right])
        self.parent[left], self.parent[right] = k, k
        # the box the first `shared` bits fix (past 63: the bodies share a cell of the finest level)
        p = ti.min(shared, 3 * BITS)
        key = self.key_a[first]
        edge = self.edge[None]
        centre = ti.Vector.zero(ti.f64, 3)
        for c in ti.static(range(3)):
            bits = (p + 2 - c) // 3
            q = compact(key >> (2 - c)) >> (BITS - bits)
            side = edge / ti.cast(I64[1] << bits, ti.f64)
            centre[c] = (ti.cast(q, ti.f64) + 0.5) * side
        size = edge / ti.cast(I64[1] << (p // 3), ti.f64)
        mass = self.pm[last + 1] - self.pm[first]
        com = centre
        if mass > 0:
            com = (self.pmx[last + 1] - self.pmx[first]) / mass
        second = self.pmxx[last + 1] - self.pmxx[first]
        q = second - mass * ti.Vector([com[0] * com[0], com[1] * com[1], com[2] * com[2], com[0] * com[1],
                                       com[0] * com[2], com[1] * com[2]])
        offset = (com - centre).norm()
        radius = size / ti.min(ti.cast(theta, ti.f64), 1.0) + offset
        c = com + self.corner[None]
        self.node[k] = ti.Vector([c[0], c[1], c[2], mass, radius * radius, q[0], q[1], q[2], q[3], q[4], q[5],
                                  0, 0, 0, 0, 0], self.real)
        self.node[k][11] = self.as_real(first)
        self.node[k][12] = self.as_real(last)
        self.node[k][13] = self.as_real(left)

    @ti.func
    def as_real(self, v):
        """An i32 as the bits of a real (a record's integer field)."""
        return ti.bit_cast(ti.cast(v, self.int_type), self.real)

    @ti.func
    def as_int(self, r):
        """The i32 whose bits `as_real` stored."""
        return ti.cast(ti.bit_cast(r, self.int_type), ti.i32)

    @ti.func
    def escape_of(self, k, m):
        """The node after k's subtree in depth-first order: the right sibling of k's lowest
        ancestor-or-self that is a left child; −1 when there is none."""
        found = -1
        c = k
        while c != 0 and found == -1:
            p = self.parent[c]
            if self.span[p][2] == c:
                found = self.span[p][3]
            c = p
        return found

    # -- walks ----------------------------------------------------------------------------------
    @ti.func
    def mark_groups(self, n, m):
        """group_end[s] = the last body of the group that starts at body s (else −1): the groups
        are the largest nodes of at most GROUP bodies (a leaf whose parent holds more is one alone)."""
        for s in range(n):
            self.group_end[s] = -1
        for k in range(2 * n):
            if k < 2 * m - 1:
                first, last = k - (m - 1), k - (m - 1)
                if k < m - 1:
                    first, last = self.span[k][0], self.span[k][1]
                above = GROUP + 1
                if k != 0:
                    span = self.span[self.parent[k]]
                    above = span[1] - span[0] + 1
                if last - first < GROUP and above > GROUP:
                    self.group_end[first] = last

    @ti.func
    def walk_group(self, g0, g1, eps2, energy: ti.template()):
        """For each body s of the group g0 … g1 (key order; lane k is body g0 + k, lanes past g1
        copy g1 and are not used): Σ M (c − x_s)/(|c − x_s|² + ε²)^{3/2} over the nodes accepted
        for the group's bounding box (the distance from c to the box > r_n) and the exact terms of
        the bodies of the small opened nodes, as three GROUP-vectors (x, y, z components); energy:
        Σ M/√(|c − x_s|² + ε²), one GROUP-vector. The lanes are registers (no memory in the sums)."""
        gx = ti.Vector.zero(self.real, GROUP)
        gy, gz = gx, gx
        for k in ti.static(range(GROUP)):
            x = self.body[ti.min(g0 + k, g1)]
            gx[k], gy[k], gz[k] = x[0], x[1], x[2]
        lo = ti.Vector([gx.min(), gy.min(), gz.min()])
        hi = ti.Vector([gx.max(), gy.max(), gz.max()])
        lane = ti.Vector([k for k in range(GROUP)]) + g0
        ax, ay, az = gx * 0, gx * 0, gx * 0
        u = gx * 0
        inner = self.m[None] - 1
        node = 0
        while node >= 0:
            first, last, nxt = 0, -1, -1
            if node < inner:
                c = ti.Vector([self.node[node][0], self.node[node][1], self.node[node][2]])
                gap = ti.max(lo - c, 0) + ti.max(c - hi, 0)
                if gap.dot(gap) > self.node[node][4]:
                    if ti.static(COUNT):
                        self.terms[None] += g1 - g0 + 1
                    q = ti.Vector([self.node[node][5], self.node[node][6], self.node[node][7],  # (word by word:
                                   self.node[node][8], self.node[node][9], self.node[node][10]])  # see NOTE)
                    trace = q[0] + q[1] + q[2]
                    dx, dy, dz = self.node[node][0] - gx, self.node[node][1] - gy, self.node[node][2] - gz
                    inv = 1 / (dx * dx + dy * dy + dz * dz + eps2)
                    r1 = ti.sqrt(inv)
                    r3 = r1 * inv
                    r5 = r3 * inv
                    qx = q[0] * dx + q[3] * dy + q[4] * dz  # Q d
                    qy = q[3] * dx + q[1] * dy + q[5] * dz
                    qz = q[4] * dx + q[5] * dy + q[2] * dz
                    qdd = qx * dx + qy * dy + qz * dz
                    if ti.static(energy):
                        u += self.node[node][3] * r1 + (1.5 * qdd * inv - 0.5 * trace) * r3
                    else:
                        w = self.node[node][3] * r3 + (7.5 * qdd * inv - 1.5 * trace) * r5
                        ax, ay, az = ax + dx * w - 3 * qx * r5, ay + dy * w - 3 * qy * r5, az + dz * w - 3 * qz * r5
                    nxt = self.as_int(self.node[node][14])
                else:
                    first, last = self.as_int(self.node[node][11]), self.as_int(self.node[node][12])
                    if last - first < LEAF:
                        nxt = self.as_int(self.node[node][14])
                    else:
                        first, last, nxt = 0, -1, self.as_int(self.node[node][13])
            else:
                first, last, nxt = node - inner, node - inner, self.escape[node]
            for t in range(first, last + 1):
                if ti.static(COUNT):
                    self.terms[None] += g1 - g0 + 1
                mass = self.body[t][3]
                dx, dy, dz = self.body[t][0] - gx, self.body[t][1] - gy, self.body[t][2] - gz
                s2 = dx * dx + dy * dy + dz * dz + eps2
                other = lane != t  # (a body on itself: d = 0, dropped)
                if ti.static(energy):
                    u += ti.select(other, mass / ti.sqrt(s2), 0)
                else:
                    w = ti.select(other, mass / (s2 * ti.sqrt(s2)), 0)
                    ax, ay, az = ax + dx * w, ay + dy * w, az + dz * w
            node = nxt
        result = ti.Matrix.cols([ax, ay, az])
        if ti.static(energy):
            result = ti.Matrix.cols([u, u, u])
        return result

    @ti.func
    def add_forces(self, state, G, softening):
        """state.f[i] += f_i (module docstring) for every living body, from the last build."""
        eps2 = softening * softening
        for g in range(state.n):
            g1 = self.group_end[g]
            if g1 >= 0:
                a = self.walk_group(g, g1, eps2, False)
                for k in ti.static(range(GROUP)):
                    if g + k <= g1:
                        f = ti.Vector([a[k, 0], a[k, 1], a[k, 2]]) * (G * self.body[g + k][3])
                        state.f[self.slot_a[g + k]] += f

    @ti.func
    def add_potential(self, state, G, softening, total: ti.template(), k):
        """total[k] += U = ½ Σ_i −G m_i Σ M/√(d² + ε²) [J] (float64), from the last build."""
        eps2 = softening * softening
        for g in range(state.n):
            g1 = self.group_end[g]
            if g1 >= 0:
                a = self.walk_group(g, g1, eps2, True)
                u = ti.cast(0, ti.f64)
                for lane in ti.static(range(GROUP)):
                    if g + lane <= g1:
                        u += ti.cast(G * self.body[g + lane][3], ti.f64) * ti.cast(a[lane, 0], ti.f64)
                total[k] += -0.5 * u
