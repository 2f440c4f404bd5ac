"""Tuning at scale: gain sets, scenarios, the loop-evaluation interface, executors (a local
process pool or a Ray cluster), ``bicopter autotune`` and ``bicopter sweep`` (docs/tuning.md)."""
