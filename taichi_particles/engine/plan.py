"""The run plan: which steps produce frames, and how often control returns to Python.

A run asks for two kinds of frames: recorded frames (a trajectory) every
`record_every` steps, and movie frames every `movie_every` steps; each kind
also takes the first and the last state. Nothing else is copied off the
device: with neither, a run takes no snapshot at all. Between returns to
Python (`chunk`) the watchdog is read and the progress bar moves, from the
step counter alone.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..io.interrupt import shielded
from .system import WATCH_EVERY

SERIAL_CHUNK_VALUES = 2**20  # particle-steps per serial launch when no frame is wanted (progress cadence)
FRAMES_IN_FLIGHT_BYTES = 2**24  # frames of one chunk held before they reach the outputs (parallel path)


@dataclass(frozen=True)
class RunPlan:
    steps: int
    """steps to run"""
    record_every: int = 0
    """recorded frames at step counts that are multiples of this (and the first and last); 0: none"""
    movie_every: int = 0
    """movie frames likewise; 0: none"""
    movie_period: float = 0.0
    """> 0: movie frames instead at the steps nearest to k·movie_period (steps per video frame,
    1 / (fps dt), a real number), so frame k shows t = k / fps without drift; 0: movie_every"""
    return_each_frame: bool = False
    """return to Python after every frame (so a hook can tune parameters between frames)"""

    def __post_init__(self):
        for name in ("steps", "record_every", "movie_every"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 0:
                raise ValueError(f"{name} must be an integer >= 0, got {value!r}")
        if not (math.isfinite(self.movie_period) and self.movie_period >= 0):
            raise ValueError(f"movie_period must be a finite number >= 0, got {self.movie_period!r}")

    def movie_steps(self, start: int) -> list[int]:
        """Step counts of the movie frames of a timed plan: start + round(k·movie_period),
        k = 0, 1, ..., as long as they lie inside the run."""
        count = math.floor(self.steps / self.movie_period + 1e-9)
        return [start + round(k * self.movie_period) for k in range(count + 1)]

    @property
    def snapshot_every(self) -> int:
        """Steps between snapshots: every step count that some output wants is a multiple."""
        wanted = [k for k in (self.record_every, self.movie_every) if k]
        return math.gcd(*wanted) if wanted else 0

    @property
    def stepping_every(self) -> int:
        """The snapshot interval the system steps with: 0 when it exceeds the run (then only
        the first and last frames are taken, and no interval reaches an i32 kernel argument)."""
        return self.snapshot_every if self.snapshot_every <= self.steps else 0

    def wants(self, every: int, k: int, start: int) -> bool:
        """Whether an output taking a frame every `every` steps wants the frame at step count k."""
        return bool(every) and (k % every == 0 or k in (start, start + self.steps))

    def chunk(self, system) -> int:
        """Steps per call into the system: a history buffer's worth of frames (serial), or
        every frame / every watchdog interval, whichever is longer (parallel), but never more
        frames than FRAMES_IN_FLIGHT_BYTES hold, so memory stays flat whatever the run."""
        every = self.stepping_every
        if self.return_each_frame and every:
            return every
        if system.serial:
            return every * system.history_frames if every else max(1, SERIAL_CHUNK_VALUES // max(system.state.n, 1))
        if not every:
            return WATCH_EVERY
        frames = min(WATCH_EVERY // every, FRAMES_IN_FLIGHT_BYTES // max(system.state.frame_bytes(), 1))
        return every * max(1, frames)


def execute(sim, plan: RunPlan, on_frame=None, on_progress=None) -> None:
    """Run `plan` on a Simulation. `on_frame(step, frame, record, film)` gets each snapshot
    with whether the trajectory and the movie want it; `on_progress(steps_done)` is called
    after each chunk. On a watchdog stop the good frames are delivered, then the
    SimulationBlowUp is raised."""
    from ..errors import SimulationBlowUp

    if plan.movie_period:
        return _execute_timed(sim, plan, on_frame, on_progress)
    start = sim.step_count
    end = start + plan.steps
    every = plan.stepping_every

    def emit(k: int, frame: dict) -> None:
        record, film = plan.wants(plan.record_every, k, start), plan.wants(plan.movie_every, k, start)
        if on_frame is not None and (record or film):
            on_frame(k, frame, record, film)

    if plan.snapshot_every:
        emit(start, sim.snapshot())
    chunk = plan.chunk(sim.system)
    try:
        while sim.step_count < end:
            # A Ctrl-C during a chunk waits for its end (≲ 1 s; a second one does not wait), so the
            # step count and the frames the chunk took are kept; a later interruption loses nothing.
            with shielded():
                for k, frame in sim.step(min(chunk, end - sim.step_count), every):
                    emit(k, frame)
            if on_progress is not None:
                on_progress(sim.step_count - start)
        if plan.snapshot_every and plan.steps and (not every or sim.step_count % every):
            emit(sim.step_count, sim.snapshot())
    except SimulationBlowUp as err:
        for k, frame in err.frames:
            emit(k, frame)
        raise


def _execute_timed(sim, plan: RunPlan, on_frame, on_progress) -> None:
    """execute() for movie frames at the steps nearest to k·movie_period: the system steps
    to each such step (recorded frames at multiples of record_every come out on the way),
    and the frame is snapshotted there."""
    from ..errors import SimulationBlowUp

    start = sim.step_count
    end = start + plan.steps
    targets, i = plan.movie_steps(start), 0
    every = plan.record_every if plan.record_every <= plan.steps else 0

    def emit(k: int, frame: dict, record: bool) -> None:
        nonlocal i
        film = i < len(targets) and k == targets[i]
        i += film
        if on_frame is not None and (record or film):
            on_frame(k, frame, record, film)

    emit(start, sim.snapshot(), bool(plan.record_every))
    chunk = plan.chunk(sim.system)
    try:
        while sim.step_count < end:
            stop = min(end, sim.step_count + chunk, targets[i] if i < len(targets) else end)
            with shielded():
                for k, frame in sim.step(stop - sim.step_count, every):
                    emit(k, frame, plan.wants(plan.record_every, k, start))
            k = sim.step_count
            last_record = bool(plan.record_every) and k == end and (not every or k % every)
            if (i < len(targets) and k == targets[i]) or last_record:
                emit(k, sim.snapshot(), last_record)
            if on_progress is not None:
                on_progress(k - start)
    except SimulationBlowUp as err:
        for k, frame in err.frames:
            emit(k, frame, plan.wants(plan.record_every, k, start))
        raise
