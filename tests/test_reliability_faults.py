"""Faults around files and processes: a failed or refused write leaves the previous file
intact and no temporary file; a second writer of an output is refused; Ctrl-C in a single
run exits 130 with the partial result marked interrupted; a numerical failure of the
equilibrium is a recorded failure (exit 1), not a traceback."""

from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import pytest
from typer.testing import CliRunner

from kneesim.cli import app
from kneesim.errors import KneesimUserError
from kneesim.output import hdf5
from kneesim.output.hdf5 import atomic_h5, lock_path, output_lock

KNEESIM = str(Path(sys.executable).parent / "kneesim")
STATIC = "exercise: static_equilibrium\noutput: {path: %s}\n"


def _previous(path: Path) -> Path:
    with h5py.File(path, "w") as f:
        f.attrs["format"] = "kneesim-result"
        f.attrs["status"] = "ok"
    return path


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if ".tmp-" in p.name)


def test_a_failed_write_keeps_the_previous_file(tmp_path):
    out = _previous(tmp_path / "r.h5")
    before = out.read_bytes()
    with pytest.raises(KneesimUserError, match="no space left on device") as info:
        with atomic_h5(out, mode="a") as f:
            f.attrs["status"] = "running"
            raise OSError(errno.ENOSPC, "No space left on device")
    assert "intact" in str(info.value)
    assert out.read_bytes() == before and _leftovers(tmp_path) == []


def test_a_full_disk_is_refused_before_writing(tmp_path, monkeypatch):
    out = _previous(tmp_path / "r.h5")
    before = out.read_bytes()

    class Full:
        f_bavail, f_frsize = 10, 4096

    monkeypatch.setattr(hdf5.os, "statvfs", lambda _: Full())
    with pytest.raises(KneesimUserError, match="kB free"):
        with atomic_h5(out, mode="a") as f:
            f.attrs["status"] = "changed"
    assert out.read_bytes() == before and _leftovers(tmp_path) == []


def test_an_interrupt_during_a_write_removes_the_temporary_file(tmp_path):
    out = _previous(tmp_path / "r.h5")
    with pytest.raises(KeyboardInterrupt):
        with atomic_h5(out, mode="a"):
            raise KeyboardInterrupt
    assert _leftovers(tmp_path) == []
    with h5py.File(out) as f:
        assert f.attrs["status"] == "ok"


def test_an_output_that_is_a_directory(tmp_path):
    with pytest.raises(KneesimUserError, match="is a directory"):
        with atomic_h5(tmp_path):
            pass


def test_a_second_writer_is_refused(tmp_path):
    out = tmp_path / "r.h5"
    with output_lock(out):
        assert lock_path(out).exists()
        with pytest.raises(KneesimUserError, match="another kneesim process"):
            with output_lock(out):
                pass
        scenario = tmp_path / "s.yaml"
        scenario.write_text(STATIC % out)
        result = CliRunner().invoke(app, ["run", str(scenario)])
        assert result.exit_code == 2 and "another kneesim process" in result.output
    assert not lock_path(out).exists()
    with output_lock(out):  # released: the next writer gets it
        pass


def test_a_lock_held_by_another_process(tmp_path):
    out = tmp_path / "r.h5"
    holder = subprocess.Popen([sys.executable, "-c", (
        "import sys, time\nfrom kneesim.output.hdf5 import output_lock\n"
        f"with output_lock({str(out)!r}):\n    print('held', flush=True)\n    time.sleep(30)\n"
    )], stdout=subprocess.PIPE, text=True)  # fmt: skip
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(KneesimUserError, match="another kneesim process"):
            with output_lock(out):
                pass
    finally:
        holder.kill()
        holder.wait()
        holder.stdout.close()
    with output_lock(out):  # the lock died with its process
        pass


def test_equilibrium_numerical_failure_is_a_recorded_failure(tmp_path, monkeypatch):
    import kneesim.exercises.seated as seated
    import kneesim.runner as runner

    def broken(*args, **kwargs):
        raise ValueError("Residuals are not finite in the initial point.")

    monkeypatch.setattr(seated, "solve_seated_equilibrium", broken)
    scenario = tmp_path / "s.yaml"
    scenario.write_text(STATIC % (tmp_path / "r.h5"))
    summary = runner.run_scenario(scenario)
    assert summary.failed and summary.equilibrium["status"] == "failed"
    with h5py.File(tmp_path / "r.h5") as f:
        assert f.attrs["status"] == "failed"
        assert "not finite" in f.attrs["message"]


@pytest.mark.slow
def test_ctrl_c_in_a_single_run_marks_the_partial_result(tmp_path):
    """Undamped cases held to more periods than their 10 s limit allows (``min_periods``) run
    to that limit, about a second of wall time per frequency, so the signal lands mid-run."""
    out = tmp_path / "r.h5"
    scenario = tmp_path / "s.yaml"
    scenario.write_text("exercise: nervous_leg\nligament_model: elastic\n"
                        "excitation: {frequencies_hz: [20, 25, 30, 35, 40, 45]}\n"
                        f"steady_state: {{max_duration_s: 10, min_periods: 10000}}\n"
                        f"output: {{path: {out}}}\n")  # fmt: skip
    proc = subprocess.Popen([KNEESIM, "run", str(scenario)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        deadline = time.monotonic() + 300
        while not out.exists() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.2)
        assert out.exists(), proc.communicate()[1]
        time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and "interrupted" in stderr
    with h5py.File(out) as f:
        assert f.attrs["status"] == "interrupted"
    assert _leftovers(tmp_path) == [] and not lock_path(out).exists()
    assert os.path.getsize(out) > 0


def test_ctrl_c_that_lands_in_a_finaliser_stops_the_run_without_a_traceback(tmp_path, capsys):
    """SIGINT delivered inside a ``__del__`` cannot propagate; Python would print it as an
    "Exception ignored" traceback. The run is still stopped, at its next check."""
    from kneesim.study.interrupts import Interrupted, check_requested, run_interruptible

    class InterruptedWhileCollected:
        def __del__(self):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.01)  # the handler runs here, inside the finaliser

    def run():
        InterruptedWhileCollected()  # collected at once: the interrupt is unraisable
        check_requested()
        raise AssertionError("the recorded interrupt did not stop the run")

    with pytest.raises(Interrupted):
        run_interruptible(run, tmp_path / "absent.h5")
    err = capsys.readouterr().err
    assert "Traceback" not in err and "Exception ignored" not in err
    assert sys.unraisablehook is not None and signal.getsignal(signal.SIGINT) is not None


@pytest.mark.slow
def test_ctrl_c_in_a_serial_sweep(tmp_path):
    """-j 1 runs the cases in this process, inside the compiled integrator.

    Viscoelastic cases held to more periods than their 20 s limit allows (``min_periods``)
    run to that limit, about a second of wall time each, however soon they settle, so the
    signal lands inside a case (an undamped elastic case would stop after its short
    measuring window).
    """
    out = tmp_path / "s.h5"
    scenario = tmp_path / "s.yaml"
    scenario.write_text("exercise: nervous_leg\nexcitation: {frequencies_hz: [20, 30, 40, 45]}\n"
                        "steady_state: {max_duration_s: 20, min_periods: 10000}\n"
                        "sweep: {models: viscoelastic, reference: true}\n")  # fmt: skip
    proc = subprocess.Popen([KNEESIM, "sweep", "--scenario", str(scenario), "-j", "1", "-o",
                             str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)  # fmt: skip
    try:
        deadline = time.monotonic() + 300
        while not out.exists() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.2)
        assert out.exists(), proc.communicate()[1]
        time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and "--resume" in stderr
    with h5py.File(out) as f:
        assert f.attrs["status"] == "interrupted"
    assert _leftovers(tmp_path) == [] and not lock_path(out).exists()
