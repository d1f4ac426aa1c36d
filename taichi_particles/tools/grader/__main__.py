"""taichi-particles grade FILE [FILE ...] (or python -m taichi_particles.tools.grader): check the
forces and integrators each file registers, or grade a cloth scene file. Exit status 0 when every
check passes, 1 when one fails, 2 for a file that cannot be loaded (one line naming the file; no
traceback)."""
import argparse
import os
import sys

os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")


def main(argv=None, reports: list | None = None) -> int:
    """Check each FILE, print its report, return the exit status; `reports` (a list), when given,
    receives each file's FileReport (a grader calling this from Python keeps the numbers)."""
    parser = argparse.ArgumentParser(prog="python -m taichi_particles.tools.grader",
                                     description="Check your own force (@register_force) or integrator "
                                                 "(@register_integrator) in FILE.")
    parser.add_argument("files", nargs="+", metavar="FILE", help="a .py file outside the package")
    args = parser.parse_args(argv)
    from . import LoadError, check_file

    status = 0
    for path in args.files:
        try:
            report = check_file(path)
        except LoadError as err:
            print(f"error: {err}", file=sys.stderr)
            return 2
        print(report.text())
        if reports is not None:
            reports.append(report)
        status = status or (0 if report.passed else 1)
    return status


if __name__ == "__main__":
    sys.exit(main())
