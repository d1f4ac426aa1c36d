"""A progress bar for long runs (frames, simulation speed, ETA): rich on stderr in a terminal; in a
Jupyter notebook one output, updated in place (IPython display_id), that keeps its final state.

Rich's own Jupyter support draws through ipywidgets (without them it warns and shows nothing, and
under nbclient a widget is not kept in the saved notebook): here the same rich columns are
rendered to text and HTML and the notebook's output is replaced at most every NOTEBOOK_PERIOD s.
"""
import io
import sys
import time

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

NOTEBOOK_PERIOD = 0.25
"""[s] between two redraws of a notebook's bar (each is a message to the front end)"""


def in_notebook() -> bool:
    """True inside a Jupyter kernel (an IPython shell with a kernel: Jupyter, VS Code, nbclient)."""
    ipython = sys.modules.get("IPython")
    shell = ipython.get_ipython() if ipython is not None else None
    return shell is not None and getattr(shell, "kernel", None) is not None


class NotebookBar:
    """A rich Progress drawn into one notebook output (text/plain and text/html), redrawn in place."""

    def __init__(self, progress: Progress, period: float = NOTEBOOK_PERIOD):
        from IPython.display import display

        self.progress, self.period = progress, period
        self.last = time.perf_counter()
        self.handle = display(self.bundle(), raw=True, display_id=True)

    def bundle(self) -> dict:
        """The bar now, as {"text/plain": ..., "text/html": ...}."""
        console = Console(file=io.StringIO(), record=True, width=100, color_system="truecolor",
                          force_terminal=False, force_jupyter=False)
        console.print(self.progress.get_renderable())
        text = console.export_text(clear=False).rstrip("\n")
        html = console.export_html(inline_styles=True, code_format='<pre style="font-family:monospace;'
                                                                     'line-height:normal;margin:0">{code}</pre>')
        return {"text/plain": text, "text/html": html}

    def refresh(self, force: bool = False) -> None:
        now = time.perf_counter()
        if force or now - self.last >= self.period:
            self.last = now
            self.handle.update(self.bundle(), raw=True)


class RunProgress:
    """Shows steps done out of `total`, steps/s and the ETA; silent when `quiet`."""

    def __init__(self, total: int, quiet: bool, label: str = "simulating"):
        self.total, self.t0 = total, time.perf_counter()
        self.progress, self.notebook = None, None
        if not quiet and total > 0:
            notebook = in_notebook()
            timing = TimeElapsedColumn() if notebook else TimeRemainingColumn()  # a kept bar says how long it took
            self.progress = Progress(TextColumn(label), BarColumn(), TextColumn("{task.completed}/{task.total} steps"),
                                     TextColumn("{task.fields[frames]} frames"), TextColumn("{task.fields[speed]}"),
                                     timing, console=Console(stderr=True), transient=True)
            self.task = self.progress.add_task(label, total=total, frames=0, speed="")
            if notebook:
                self.notebook = NotebookBar(self.progress)
            else:
                self.progress.start()

    def update(self, done: int, frames: int) -> None:
        if self.progress is not None:
            rate = done / max(time.perf_counter() - self.t0, 1e-9)
            self.progress.update(self.task, completed=done, frames=frames, speed=f"{rate:,.0f} steps/s")
            if self.notebook is not None:
                self.notebook.refresh()

    def close(self) -> None:
        if self.progress is not None:
            if self.notebook is not None:
                self.progress.stop_task(self.task)  # the elapsed time stops here
                self.notebook.refresh(force=True)
            else:
                self.progress.stop()
            self.progress = None
