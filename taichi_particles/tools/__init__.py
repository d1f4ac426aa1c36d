"""Tools built on the commands: benchmarks (bench/), parameter sweeps (sweep/) and the
classroom grader for students' forces, integrators and cloth scenes (grader/)."""
