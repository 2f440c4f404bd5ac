"""Tuning at scale: gain sets, scenarios, the loop-evaluation interface, executors
(:mod:`.parallel`: a local process pool or a Ray cluster), what ``bicopter autotune`` and
``bicopter sweep`` run (docs/tuning.md)."""
