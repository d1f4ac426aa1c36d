"""A progress bar for long runs (frames, simulation speed, ETA), on stderr."""
import time

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn


class RunProgress:
    """Shows steps done out of `total`, steps/s and the ETA; silent when `quiet`."""

    def __init__(self, total: int, quiet: bool, label: str = "simulating"):
        self.total, self.t0 = total, time.perf_counter()
        self.progress = None
        if not quiet and total > 0:
            self.progress = Progress(TextColumn(label), BarColumn(), TextColumn("{task.completed}/{task.total} steps"),
                                     TextColumn("{task.fields[frames]} frames"), TextColumn("{task.fields[speed]}"),
                                     TimeRemainingColumn(), console=Console(stderr=True), transient=True)
            self.task = self.progress.add_task(label, total=total, frames=0, speed="")
            self.progress.start()

    def update(self, done: int, frames: int) -> None:
        if self.progress is not None:
            rate = done / max(time.perf_counter() - self.t0, 1e-9)
            self.progress.update(self.task, completed=done, frames=frames, speed=f"{rate:,.0f} steps/s")

    def close(self) -> None:
        if self.progress is not None:
            self.progress.stop()
            self.progress = None
