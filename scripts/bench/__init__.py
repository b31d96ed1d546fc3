"""Benchmarks of the fmpy-driven GearPair sweep (figures printed, never timed tests).

Run them all with ``scripts/bench/run-all``; see docs/PERFORMANCE.md for what each one measures."""
