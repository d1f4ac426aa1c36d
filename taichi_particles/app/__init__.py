"""The commands, apart from argument parsing (cli.py): run (run.py; and `film()` for scripts),
render TRAJ (replay.py), check, export, plot, demo and the gallery (demos.py, gallery.py),
the interactive window (window.py)."""
