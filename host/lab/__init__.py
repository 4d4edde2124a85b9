"""Research on the robot: presets, one experiment as a pure function of its spec,
the evaluation, sweeps, the studies, store and pages of ``djsm results``, the
Q-learning baseline and the benchmarks.  Builds on every room before it."""
