"""GearPair analysis: drive the GearPair FMU through fmpy, classify motions, sweep parameters,
study frequency responses, basins of attraction, two-parameter maps and periodic orbits (stable
and unstable, continued in a parameter), draw figures and write the reproduction report of
Wang, Shan & Chen (2022).

Modules: driver (fmpy driver; FMU log messages in errors), classify (period-n / quasi-periodic
with closed invariant curves / chaos / unresolved), sweep (fixed IC, continuation, several ICs),
parallel (work units on local processes or Dask, FMU shipping), point (one point in detail),
response (frequency response with omega continuation), basins (basins of attraction), maps
(two-parameter maps), shooting (periodic orbits by Newton on the Poincaré map with the FMU's
monodromy matrix), continuation (pseudo-arclength branches of periodic orbits with their Floquet
multipliers, period doublings, folds, branch switching), orbits (the ``gearpair orbits``
study), figures (PNG), output (the result envelope: strict JSON, CSV, one loader), reproduce
(the paper's whole analysis), report (REPRODUCTION.md from measured data), cross_check (the FMI
Cross-Check tree), cli and commands (the ``gearpair`` command: one module per subcommand)."""

__version__ = "0.1.0"
