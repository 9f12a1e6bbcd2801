"""A sweep on a Dask LocalCluster (loopback only) gives what the local executor gives."""

from __future__ import annotations

import numpy as np
import pytest

from kneesim.output.sweep_results import read_sweep
from kneesim.study.schema import sweep_from_mapping
from kneesim.study.sweep import ExecutionSettings, run_sweep

pytest.importorskip("distributed")

SWEEP = {
    "exercise": "nervous_leg",
    "excitation": {"frequencies_hz": [30, 40]},
    "steady_state": {"min_periods": 4, "max_duration_s": 0.3, "samples_per_period": 40},
    "sweep": {"conditions": [{"deficiencies": {"PCL": 0.5}}], "models": ["viscoelastic"]},
}


def test_dask_local_cluster_matches_the_local_executor(tmp_path):
    sc = sweep_from_mapping(SWEEP, "test")
    local = run_sweep(sc, "test", tmp_path / "local.h5", execution=ExecutionSettings(workers=1))
    dask = run_sweep(sc, "test", tmp_path / "dask.h5",
                     execution=ExecutionSettings(executor="dask", workers=2))  # fmt: skip
    assert "127.0.0.1" in dask.executor
    assert not local.failed and not dask.failed
    a, b = read_sweep(tmp_path / "local.h5"), read_sweep(tmp_path / "dask.h5")
    for name, values in a.grid.items():
        if name != "wall_time":
            assert np.array_equal(values, b.grid[name], equal_nan=True), name
    for name in ("relative_amplitude", "phase", "peak_fibre_force", "n_rhs", "case_hash"):
        assert np.array_equal(a.runs[name], b.runs[name], equal_nan=a.runs[name].dtype.kind
                              == "f"), name  # fmt: skip
    assert np.array_equal(a.modes["natural_frequency"], b.modes["natural_frequency"],
                          equal_nan=True)  # fmt: skip


def test_a_local_cluster_takes_a_free_port_when_the_dask_default_is_held(knee):
    """Two local clusters at once (two sweeps, two test processes): the second must not
    warn (an error here, warnings being errors) that Dask's default port 8787 is taken."""
    pytest.importorskip("distributed")
    import socket

    from kneesim.study.executors import make_executor

    with socket.socket() as held:
        try:
            held.bind(("", 8787))
            held.listen()
        except OSError:
            pass  # already held by something else: the same situation
        executor = make_executor(knee, "dask", workers=1)
        executor.close()
