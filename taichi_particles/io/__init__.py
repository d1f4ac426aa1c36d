"""Recordings and outputs that survive failure: the recording header, trajectories in memory and
on disk, exports, checked paths, atomic writes, signals.

- header.py: ``Header``, what a run stores once besides its frames, as plain data (every reader
  of a run needs only it and the frames); trajectory.py: ``Trajectory``, frames kept in memory;
- export.py, export_usd.py: ply, vtu, csv and usd exports (frames.py: the living particles);
- paths.py: ``check_output`` (before simulating), ``atomic_output``, ``OutputError``;
- trajectory_file.py: ``open_writer`` (.npz in memory, .h5 streamed: hdf5.py), ``read_trajectory``
  (trajectory_read.py); writer.py: what both writers share;
- layout.py: the trajectory file's arrays and the check writers and reader share;
- interrupt.py: ``interruptible`` turns SIGINT / SIGTERM into ``Interrupted``; ``shielded``.

Nothing here imports h5py until an HDF5 file is opened.
"""
from .interrupt import Interrupted, interruptible, shielded
from .paths import OutputError, atomic_output, check_output
from .trajectory import Trajectory, load_trajectory
from .trajectory_file import H5Writer, NpzWriter, TrajectoryData, TrajectoryWriter, open_writer, read_trajectory

__all__ = ["H5Writer", "Interrupted", "NpzWriter", "OutputError", "TrajectoryData", "TrajectoryWriter",
           "Trajectory", "atomic_output", "check_output", "interruptible", "load_trajectory", "open_writer",
           "read_trajectory", "shielded"]
