"""Test-only: the process-test harness (:mod:`.harness`) and the suite's pytest plugins."""
