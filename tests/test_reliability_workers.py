"""A local worker process that dies mid-sweep: the pool restarts and the lost tasks run
again (within the retry budget of kneesim.study.executors)."""

from __future__ import annotations

import os
import signal
import time

import pytest


@pytest.mark.slow
def test_a_dead_local_worker_restarts_the_pool(knee):
    """SIGKILL of a worker mid-sweep: the pool restarts, the lost tasks run again."""
    import numpy as np

    from kneesim.exercises.nervous_leg_sweep import SeatedStageSettings
    from kneesim.model.knee import resolve_strengths
    from kneesim.study.executors import ProcessExecutor
    from kneesim.study.worker import STATUS_OK, StageTask

    executor = ProcessExecutor(knee, 2)
    try:
        strengths = tuple(float(s) for s in resolve_strengths({}))
        for k in range(6):
            settings = SeatedStageSettings(float(np.radians(90)), ("elastic",), False)
            executor.submit(StageTask("nervous_leg", k, f"c{k}", strengths, settings))
        records = executor.wait(0.5)
        victim = next(iter(executor._pool._processes))
        os.kill(victim, signal.SIGKILL)
        deadline = time.monotonic() + 300
        while executor.pending and time.monotonic() < deadline:
            records += executor.wait(1.0)
    finally:
        executor.close()
    assert executor.restarts >= 1
    assert sorted(r.condition_index for r in records) == list(range(6))
    assert all(r.status == STATUS_OK for r in records), [r.message for r in records]
