"""Where a tune's trials run: here (one after another) or on N local processes (--jobs N).

Both take sweep Tasks (`submit(key, task)`) and hand back finished ones (`done()` -> (key,
TaskResult)), so the search asks Optuna for a new trial as soon as one ends. A process keeps its
Simulation between trials of the same structural values (sweep/worker.py's Workspace).
"""
from __future__ import annotations

from collections import deque

from ..sweep.worker import Workspace, run_task


class Here:
    """Trials in this process, in the order submitted; `probe` (a Simulation of the scene, built
    to sort the paths) runs the tunable-only trials."""

    def __init__(self, tune_id: str, probe=None):
        self.space, self.queue = Workspace(tune_id), deque()
        if probe is not None:
            self.space.ready[()] = probe

    def submit(self, key, task) -> None:
        self.queue.append((key, task))

    def done(self):
        key, task = self.queue.popleft()
        return key, run_task(task, self.space)

    def close(self) -> None:
        self.space.close()


class Processes:
    """--jobs N: N spawned processes (concurrent.futures); each initialises Taichi once."""

    def __init__(self, jobs: int):
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        self.pool = ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn"))
        self.futures = {}

    def submit(self, key, task) -> None:
        self.futures[self.pool.submit(run_task, task)] = key

    def done(self):
        from concurrent.futures import FIRST_COMPLETED, wait

        finished, _ = wait(self.futures, return_when=FIRST_COMPLETED)
        future = min(finished, key=lambda f: self.futures[f])
        return self.futures.pop(future), future.result()

    def close(self) -> None:
        """End the workers now if trials are still running (Ctrl-C), else let them exit."""
        if self.futures:
            for process in list((getattr(self.pool, "_processes", None) or {}).values()):
                process.terminate()
        self.pool.shutdown(wait=True, cancel_futures=True)
