"""taichi-particles grade FILE [FILE ...] (or python -m taichi_particles.tools.grader): check the
forces and integrators each file registers, or grade a cloth scene file. Exit status 0 when every
check passes, 1 when one fails, 2 for a file that cannot be loaded (one line naming the file; no
traceback); with several files, the worst of theirs, every file checked.

Each file is loaded and checked in a process of its own (`--worker`, which hands its FileReport
back as JSON in a file): nothing a file does while it is loaded or checked (sys.exit, os._exit,
an atexit hook, a crash) can change the checker's exit status or another file's verdict; a
process that ends without a report is that file's load error."""
import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")


def main(argv=None, reports: list | None = None) -> int:
    """Check each FILE, print its report, return the exit status; `reports` (a list), when given,
    receives each file's FileReport (a grader calling this from Python keeps the numbers)."""
    parser = argparse.ArgumentParser(prog="python -m taichi_particles.tools.grader",
                                     description="Check your own force (@register_force) or integrator "
                                                 "(@register_integrator) in FILE.")
    parser.add_argument("files", nargs="+", metavar="FILE", help="a .py file outside the package")
    parser.add_argument("--worker", metavar="RESULT.json", help=argparse.SUPPRESS)  # check FILE here, report to RESULT
    args = parser.parse_args(argv)
    if args.worker:
        return _worker(args.files, Path(args.worker))
    from .report import FileReport

    status = 0
    for path in args.files:
        result = _check_in_own_process(path)
        if "report" not in result:
            print(f"error: {result['error']}", file=sys.stderr)
            status = 2
            continue
        report = FileReport.from_dict(result["report"])
        print(report.text())
        if reports is not None:
            reports.append(report)
        status = max(status, 0 if report.passed else 1)
    return status


def _write(result: Path, data: dict) -> None:
    """Replace the worker's result file (write, then rename: never half a file)."""
    part = result.with_suffix(".part")
    part.write_text(json.dumps(data), encoding="utf-8")
    os.replace(part, result)


def _worker(files: list, result: Path) -> int:
    """In the process the parent started for one file: check it and write {"report": ...} or
    {"error": one line} to `result` ({"stage": ...} while it works), then end at once (os._exit:
    no atexit hook of the file's runs after its verdict is written)."""
    from ... import runtime
    from . import LoadError, check_file, check_loaded, load_file

    (path,) = files
    _write(result, {"stage": "loading"})
    try:
        runtime.init("cpu")
        if str(path).endswith(".toml"):
            report = check_file(path)
        else:
            loaded = load_file(path)  # sys.exit while loading: a LoadError (load.py)
            _write(result, {"stage": "checking"})
            report = check_loaded(path, *loaded)
        _write(result, {"report": report.to_dict()})
    except LoadError as err:
        _write(result, {"error": str(err)})
    except SystemExit as err:  # from the file's code while its classes were checked
        _write(result, {"error": f"{path}: called sys.exit({err.code!r}) while being checked; a checked file only "
                                 "defines and registers its classes"})
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


def _check_in_own_process(path: str) -> dict:
    """{"report": FileReport.to_dict()} or {"error": one line naming the file}, from a worker process;
    the worker's output (the file's own prints, Taichi's warnings) is passed on."""
    import taichi_particles

    env = dict(os.environ)
    root = str(Path(taichi_particles.__file__).resolve().parents[1])  # the worker imports this same package
    env["PYTHONPATH"] = os.pathsep.join([root] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    with tempfile.TemporaryDirectory(prefix="taichi_particles_grade_") as folder:
        result = Path(folder) / "result.json"
        run = subprocess.run([sys.executable, "-m", "taichi_particles.tools.grader", "--worker", str(result), "--",
                              str(path)], stdin=subprocess.DEVNULL, capture_output=True, text=True, env=env)
        sys.stdout.write(run.stdout)
        sys.stderr.write(run.stderr)
        try:
            data = json.loads(result.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            data = {}
    if not isinstance(data, dict):
        data = {}
    if "report" in data or "error" in data:
        return data
    how = f"killed by signal {-run.returncode}" if run.returncode < 0 else f"exit status {run.returncode}"
    when = {"loading": "while loading it", "checking": "while its classes were checked"}.get(data.get("stage"),
                                                                                           "before loading it")
    return {"error": f"{path}: the checker's process ended {when} ({how}), with no report: a checked file only "
                     "defines and registers its classes (no sys.exit or os._exit, nor an atexit hook that calls them)"}

if __name__ == "__main__":
    sys.exit(main())
