"""The wall-clock watchdog: a case past its time limit is stopped and recorded as failed,
the other cases go on; a single run past its limit ends with one line and exit 1."""

from __future__ import annotations

import math
import subprocess
import sys
import threading
import time
from dataclasses import dataclass

import h5py
import pytest

from kneesim.config.limits import (
    MIN_TIME_LIMIT_S,
    TIME_LIMIT_ENV,
    configured_time_limit_s,
    default_time_limit_s,
)
from kneesim.errors import KneesimUserError
from kneesim.study import executors
from kneesim.study.interrupts import TimeLimitExceeded, time_limit

#: Short limits of these tests [s] and how long a deliberately slow task would run [s].
TINY_LIMIT_S = 0.3
SLOW_TASK_S = 60.0


def _spin(seconds: float) -> int:
    """Pure-Python work for ``seconds`` (the watchdog reaches it at every bytecode)."""
    end, n = time.monotonic() + seconds, 0
    while time.monotonic() < end:
        n += 1
    return n


@dataclass(frozen=True)
class _Record:
    hash: str
    status: str
    message: str
    wall_time_s: float = 0.0
    worker: str = ""


@dataclass(frozen=True)
class SpinTask:
    """A task that computes for ``seconds`` of wall-clock time (picklable for the pool)."""

    hash: str
    seconds: float

    def run(self, knee):
        _spin(self.seconds)
        return _Record(self.hash, "ok", "")

    def failed(self, message: str):
        return _FailedRecord(self.hash, "failed", message)


@dataclass
class _FailedRecord:
    hash: str
    status: str
    message: str
    wall_time_s: float = 0.0
    worker: str = ""


@dataclass(frozen=True)
class SleepTask(SpinTask):
    """A task blocked in one C call (``time.sleep``): only killing its process stops it."""

    def run(self, knee):
        time.sleep(self.seconds)
        return _Record(self.hash, "ok", "")


def test_default_limit_is_derived_from_the_work_estimate():
    assert default_time_limit_s(0) == MIN_TIME_LIMIT_S
    assert default_time_limit_s(4000) == MIN_TIME_LIMIT_S  # a default nervous-leg case
    assert default_time_limit_s(60_000) == pytest.approx(600.0)  # 60 s simulated, 1 ms steps
    assert default_time_limit_s(float("nan")) == MIN_TIME_LIMIT_S


@pytest.mark.parametrize("text", ["abc", "-1", "nan", "inf", "1e999"])
def test_a_malformed_setting_is_a_user_error(text):
    with pytest.raises(KneesimUserError, match=TIME_LIMIT_ENV):
        configured_time_limit_s({TIME_LIMIT_ENV: text})


def test_the_setting_and_zero_turns_it_off():
    assert configured_time_limit_s({}) is None
    assert configured_time_limit_s({TIME_LIMIT_ENV: "2.5"}) == 2.5
    assert configured_time_limit_s({TIME_LIMIT_ENV: "0"}) == math.inf


def test_time_limit_stops_python_work_in_the_main_thread():
    start = time.monotonic()
    with pytest.raises(TimeLimitExceeded, match="time limit of 0.3 s"), time_limit(TINY_LIMIT_S):
        _spin(SLOW_TASK_S)
    assert time.monotonic() - start < SLOW_TASK_S / 2


def test_time_limit_stops_work_in_another_thread():
    """Dask runs tasks in worker threads: the watchdog must reach them too."""
    outcome: list[str] = []

    def body():
        try:
            with time_limit(TINY_LIMIT_S):
                _spin(SLOW_TASK_S)
            outcome.append("finished")
        except TimeLimitExceeded:
            outcome.append("stopped")

    thread = threading.Thread(target=body)
    thread.start()
    thread.join(SLOW_TASK_S / 2)
    assert outcome == ["stopped"]


def test_work_within_the_limit_is_untouched():
    """No exception fires after the body has finished in time, even much later."""
    with time_limit(TINY_LIMIT_S):
        _spin(0.01)
    _spin(2 * TINY_LIMIT_S)  # past the limit: nothing may be raised here
    with time_limit(None):
        _spin(0.01)


def test_time_in_numba_compilation_is_not_counted():
    """A compile longer than the limit (numba's compiler-lock events) is not charged, and
    the exception never lands inside it; the case's own work still is."""
    from numba.core import event as numba_event

    with pytest.raises(TimeLimitExceeded), time_limit(TINY_LIMIT_S):
        numba_event.start_event("numba:compiler_lock")
        try:
            time.sleep(3 * TINY_LIMIT_S)  # "compiling" past the limit: not stopped here
        finally:
            numba_event.end_event("numba:compiler_lock")
        compiled_at = time.monotonic()
        _spin(TINY_LIMIT_S / 3)  # well within the limit once compilation is set aside
        reached = True
        _spin(SLOW_TASK_S)
    assert reached and time.monotonic() - compiled_at < SLOW_TASK_S / 2



def test_a_limit_reached_while_compiling_stops_the_work_soon_after():
    """The work done after a compilation that outlasted the limit is charged from the
    compiler's end: the stop comes one poll after the work's own share is used up, not
    seconds later (a worker's first case, whose kernels load from the cache, is as short
    as its limit)."""
    from numba.core import event as numba_event

    with pytest.raises(TimeLimitExceeded), time_limit(TINY_LIMIT_S):
        numba_event.start_event("numba:compiler_lock")
        try:
            time.sleep(1.1 * TINY_LIMIT_S)  # the limit falls due while "compiling"
        finally:
            numba_event.end_event("numba:compiler_lock")
        compiled_at = time.monotonic()
        _spin(SLOW_TASK_S)
    work_s = time.monotonic() - compiled_at
    # the work's share is the whole limit; a half-second poll would have let it run 0.47 s
    assert work_s < 1.25 * TINY_LIMIT_S, work_s

def test_in_process_executor_stops_the_slow_case_only(knee, monkeypatch):
    monkeypatch.setenv(TIME_LIMIT_ENV, str(TINY_LIMIT_S))
    executor = executors.InProcessExecutor(knee)
    for task in (SpinTask("fast-1", 0.01), SpinTask("slow", SLOW_TASK_S),
                 SpinTask("fast-2", 0.01)):  # fmt: skip
        executor.submit(task)
    records = []
    while executor.pending:
        records += executor.wait(0.1)
    by_hash = {r.hash: r for r in records}
    assert by_hash["fast-1"].status == by_hash["fast-2"].status == "ok"
    assert by_hash["slow"].status == "failed"
    assert "wall-clock time limit of 0.3 s" in by_hash["slow"].message
    assert by_hash["slow"].wall_time_s < SLOW_TASK_S / 2


@pytest.mark.slow
def test_process_pool_stops_slow_and_stuck_cases(knee, monkeypatch):
    """A computing case is stopped in its worker; one stuck in a C call gets its worker
    killed; the other cases finish."""
    monkeypatch.setenv(TIME_LIMIT_ENV, str(TINY_LIMIT_S))
    monkeypatch.setattr(executors, "HARD_STOP_GRACE_S", 1.0)
    executor = executors.ProcessExecutor(knee, 2)
    try:
        for task in (SpinTask("slow", SLOW_TASK_S), SleepTask("stuck", SLOW_TASK_S),
                     SpinTask("fast-1", 0.01), SpinTask("fast-2", 0.01)):  # fmt: skip
            executor.submit(task)
        records, deadline = [], time.monotonic() + 120
        while executor.pending and time.monotonic() < deadline:
            records += executor.wait(0.2)
    finally:
        executor.close()
    by_hash = {r.hash: r for r in records}
    assert set(by_hash) == {"slow", "stuck", "fast-1", "fast-2"}
    assert by_hash["fast-1"].status == by_hash["fast-2"].status == "ok", records
    assert by_hash["slow"].status == "failed" and "time limit" in by_hash["slow"].message
    assert by_hash["stuck"].status == "failed"
    assert "worker process was killed" in by_hash["stuck"].message


#: Each case integrates 3 s of undamped knee (30 periods at 10-12 Hz): about 0.3 s of work
#: even on a fast machine, so the 0.05 s limit of the test below always stops it.
SWEEP = """\
exercise: nervous_leg
excitation: {frequencies_hz: [10, 12]}
steady_state: {min_periods: 30, max_duration_s: 3.0, samples_per_period: 40}
sweep:
  conditions: [{deficiencies: {ACL: 0.05}}]
  models: [elastic]
  analysis: {modes: false}
"""
# min_periods beyond max_duration_s: every case runs its 30 s of simulated time (seconds of
# wall time), so the 0.5-s limit lands inside the first case however fast the cases run
RUN = """\
exercise: nervous_leg
excitation: {frequencies_hz: [30, 35, 40]}
steady_state: {min_periods: 10000, max_duration_s: 30.0, samples_per_period: 40}
"""


def _kneesim(args, env_limit: str, timeout_s: float = 300):
    import os

    env = dict(os.environ, **{TIME_LIMIT_ENV: env_limit})
    return subprocess.run([sys.executable, "-c", "from kneesim.cli import app; app()", *args],
                          capture_output=True, text=True, env=env, timeout=timeout_s)


@pytest.mark.slow
def test_sweep_with_a_tiny_limit_records_failed_cases(tmp_path):
    scenario = tmp_path / "sweep.yaml"
    scenario.write_text(SWEEP)
    out = tmp_path / "sweep.h5"
    proc = _kneesim(["sweep", "--scenario", str(scenario), "-o", str(out), "-j", "1"], "0.05")
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "failed"
        messages = [m.decode() if isinstance(m, bytes) else m for m in f["runs/message"][()]]
    assert messages and all("time limit of 0.05 s" in m for m in messages), messages


@pytest.mark.slow
def test_single_run_past_its_limit_is_one_line_and_keeps_finished_cases(tmp_path):
    scenario = tmp_path / "run.yaml"
    scenario.write_text(RUN)
    out = tmp_path / "run.h5"
    proc = _kneesim(["run", str(scenario), "-o", str(out)], "0.5")
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    line = [x for x in proc.stderr.splitlines() if "time limit" in x]
    assert len(line) == 1 and "0.5 s" in line[0]
    if out.exists():  # a nervous-leg result begun before the limit: never left running
        with h5py.File(out, "r") as f:
            assert f.attrs["status"] == "failed"
            assert "time limit" in str(f.attrs["message"])


def test_a_limit_that_lands_in_a_finaliser_still_stops_the_body(capsys):
    """The watchdog's exception raised inside a ``__del__`` (or a weakref callback, as
    inside h5py and numba) cannot propagate from there: Python would print "Exception
    ignored" and the body would run on past its limit. It is raised again after the
    finaliser returns."""

    class SlowToCollect:
        def __del__(self):
            deadline = time.perf_counter() + 0.3
            while time.perf_counter() < deadline:  # the limit falls due in here
                pass

    with pytest.raises(TimeLimitExceeded):
        with time_limit(0.05):
            SlowToCollect()  # collected at once, spinning in its finaliser
            deadline = time.perf_counter() + 5.0
            while time.perf_counter() < deadline:
                pass
            raise AssertionError("the limit that landed in the finaliser did not stop the body")
    err = capsys.readouterr().err
    assert "Exception ignored" not in err and "Traceback" not in err


class _RaisesInFinaliser:
    def __del__(self):
        raise ValueError("raised in a finaliser")


def test_nested_run_and_watchdog_hooks_pass_other_unraisables_on_once(tmp_path, monkeypatch):
    """A run's Ctrl-C handling with a watchdog inside it (a single run with a time limit,
    a serial sweep's cases) shares one unraisable hook, which never calls itself: an
    exception of someone else's finaliser reaches the hook installed before, once."""
    from kneesim.study.interrupts import run_interruptible

    seen = []
    monkeypatch.setattr(sys, "unraisablehook", lambda u: seen.append(type(u.exc_value)))

    def body():
        with time_limit(60.0):
            with time_limit(30.0):
                _RaisesInFinaliser()
        _RaisesInFinaliser()
        return 1

    assert run_interruptible(body, tmp_path / "absent.h5", time_limit_s=60.0) == 1
    assert seen == [ValueError, ValueError]


def _stopped_inside_compiled_code(*args, **kwargs):
    """What numba raises when the watchdog's exception lands as a compiled function returns."""
    try:
        raise TimeLimitExceeded()
    except TimeLimitExceeded as exc:
        raise SystemError("<function> returned a result with an exception set") from exc


@pytest.mark.parametrize("where", ["equilibrium", "modes"])
def test_a_stage_stopped_inside_compiled_code_is_recorded_as_the_time_limit(
        knee, monkeypatch, where):  # fmt: skip
    """The stage's own isolation (no equilibrium: a failed stage; modes: analysis only)
    must not record the watchdog's stop as a solver failure."""
    import numpy as np

    from kneesim.exercises import nervous_leg_sweep
    from kneesim.exercises.nervous_leg import NervousLeg
    from kneesim.model.knee import resolve_strengths
    from kneesim.study.worker import STATUS_FAILED, StageTask, run_task_limited

    if where == "equilibrium":
        monkeypatch.setattr(nervous_leg_sweep, "solve_seated_equilibrium",
                            _stopped_inside_compiled_code)  # fmt: skip
    else:
        monkeypatch.setattr(NervousLeg, "modes", _stopped_inside_compiled_code)
    strengths = tuple(float(s) for s in resolve_strengths({}))
    settings = nervous_leg_sweep.SeatedStageSettings(float(np.radians(90)), ("elastic",), True)
    record = run_task_limited(knee, StageTask("nervous_leg", 0, "c0", strengths, settings),
                              TINY_LIMIT_S)  # fmt: skip
    assert record.status == STATUS_FAILED
    assert f"wall-clock time limit of {TINY_LIMIT_S:g} s" in record.message, record.message


def test_a_sensitivity_sample_stopped_inside_compiled_code_is_recorded_as_the_time_limit(
        monkeypatch):  # fmt: skip
    from types import SimpleNamespace

    from kneesim.study import sensitivity
    from kneesim.study.worker import run_task_limited

    monkeypatch.setattr(sensitivity, "build_knee_model", _stopped_inside_compiled_code)
    task = SimpleNamespace(hash="s0", index=0, params=None, profiles=None, settings=((),))
    task.run = lambda knee: sensitivity.run_sample_task(task)
    task.failed = lambda message: sensitivity.SampleTask.failed(task, message)
    record = run_task_limited(None, task, TINY_LIMIT_S)
    assert record.status == "failed"
    assert f"wall-clock time limit of {TINY_LIMIT_S:g} s" in record.message, record.message
