"""GearPair analysis: drive the GearPair FMU through fmpy, classify motions, sweep parameters,
draw the paper's figures and write the reproduction report.

Modules: driver (fmpy driver), classify (period-n / quasi-periodic / chaos), sweep (fixed IC,
continuation, several ICs; local processes or Dask), point (one point in detail), figures (PNG),
reproduce (the paper's whole analysis), report (REPRODUCTION.md from measured data), cli
(``python -m gearpair``)."""

__version__ = "0.1.0"
