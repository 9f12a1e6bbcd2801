"""A real full disk: a sweep and a single run writing into a small tmpfs that fills up.

The tmpfs is mounted for the test (root, or a user allowed to mount); where mounting is not
permitted the tests are skipped with the reason mount gave. The disk is filled by another
writer while kneesim runs, as a real disk fills.
"""

from __future__ import annotations

import contextlib
import errno
import os
import subprocess
import sys
import time
from pathlib import Path

import h5py
import pytest

from kneesim.output.result_files import STATUS_RESERVE_BYTES

pytestmark = pytest.mark.slow

#: Size of the test file system [MiB]: room for the reserve and kneesim's free-space margin
#: (8 MiB) at the start, so the first writes succeed and later ones meet a full disk.
TMPFS_MIB = 16
TIMEOUT_S = 240.0
POLL_S = 0.05
SWEEP = """\
exercise: nervous_leg
excitation: {frequencies_hz: [30, 40]}
steady_state: {min_periods: 30, max_duration_s: 0.3, samples_per_period: 40}
sweep:
  conditions: [{deficiencies: {ACL: 0.05}}]
  models: [elastic]
  analysis: {modes: false}
"""
RUN = """\
exercise: nervous_leg
excitation: {frequencies_hz: [30, 35, 40]}
steady_state: {min_periods: 30, max_duration_s: 2.0, samples_per_period: 40}
"""


@pytest.fixture
def small_disk(tmp_path):
    mount_point = tmp_path / "disk"
    mount_point.mkdir()
    try:
        proc = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={TMPFS_MIB}m", "tmpfs",
                               str(mount_point)], capture_output=True, text=True, timeout=30)
    except OSError as exc:  # no mount command
        pytest.skip(f"cannot mount a tmpfs here: {exc}")
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {proc.stderr.strip() or proc.returncode}")
    try:
        yield mount_point
    finally:
        subprocess.run(["umount", "-l", str(mount_point)], capture_output=True, timeout=30)


def _fill(folder: Path) -> None:
    """Write a filler file until the file system is full."""
    block = b"\0" * 65536
    with open(folder / "filler", "wb") as fh:
        with contextlib.suppress(OSError):
            while True:
                fh.write(block)
                fh.flush()
    assert os.statvfs(folder).f_bavail * os.statvfs(folder).f_frsize < len(block)


def _kneesim(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", "from kneesim.cli import app; app()", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _fill_once_written(proc: subprocess.Popen, out: Path, disk: Path) -> tuple[str, int]:
    """Wait until kneesim has written ``out``, fill the disk, and wait for kneesim."""
    deadline = time.monotonic() + TIMEOUT_S
    while not out.exists() and proc.poll() is None:
        assert time.monotonic() < deadline, "kneesim wrote nothing in time"
        time.sleep(POLL_S)
    assert proc.poll() is None, "kneesim finished before the disk was filled"
    _fill(disk)
    _, stderr = proc.communicate(timeout=TIMEOUT_S)
    return stderr, proc.returncode


def _check_left_behind(disk: Path, out: Path) -> None:
    names = sorted(p.name for p in disk.iterdir())
    assert names == sorted(["filler", out.name]), names  # no temporary file, reserve or lock
    with h5py.File(out, "r") as f:  # readable: not corrupt
        assert f.attrs["status"] == "failed", f.attrs["status"]
        message = str(f.attrs["message"])
        assert "free" in message or "no space" in message


def _check_one_line(stderr: str, code: int) -> None:
    assert "Traceback" not in stderr, stderr
    errors = [line for line in stderr.splitlines() if line.startswith("error:")]
    assert code == 2 and len(errors) == 1, stderr
    assert "free" in errors[0] or "no space" in errors[0]


def test_sweep_onto_a_disk_that_fills(small_disk, tmp_path):
    scenario = tmp_path / "sweep.yaml"
    scenario.write_text(SWEEP)
    out = small_disk / "sweep.h5"
    args = ["sweep", "--scenario", str(scenario), "-o", str(out), "-j", "1"]
    stderr, code = _fill_once_written(_kneesim(*args), out, small_disk)
    _check_one_line(stderr, code)
    _check_left_behind(small_disk, out)
    (small_disk / "filler").unlink()  # space again: the sweep resumes and completes
    resumed = _kneesim(*args, "--resume")
    _, stderr = resumed.communicate(timeout=TIMEOUT_S)
    assert resumed.returncode == 0, stderr
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "ok"


def test_run_onto_a_disk_that_fills(small_disk, tmp_path):
    scenario = tmp_path / "run.yaml"
    scenario.write_text(RUN)
    out = small_disk / "run.h5"
    stderr, code = _fill_once_written(_kneesim("run", str(scenario), "-o", str(out)), out,
                                      small_disk)  # fmt: skip
    _check_one_line(stderr, code)
    _check_left_behind(small_disk, out)


def test_a_disk_too_small_to_start(small_disk, tmp_path):
    """Less room than the margin: refused before anything is written."""
    _fill(small_disk)
    (small_disk / "filler").unlink()
    with open(small_disk / "filler", "wb") as fh:  # leave less than the reserve free
        os.posix_fallocate(fh.fileno(), 0, TMPFS_MIB * 2**20 - STATUS_RESERVE_BYTES // 2)
    scenario = tmp_path / "run.yaml"
    scenario.write_text(RUN)
    proc = _kneesim("run", str(scenario), "-o", str(small_disk / "run.h5"))
    _, stderr = proc.communicate(timeout=TIMEOUT_S)
    _check_one_line(stderr, proc.returncode)
    assert sorted(p.name for p in small_disk.iterdir()) == ["filler"]


def test_fill_reaches_enospc(small_disk):
    """The filler really exhausts the file system (the premise of the tests above)."""
    _fill(small_disk)
    with pytest.raises(OSError) as info, open(small_disk / "more", "wb") as fh:
        fh.write(b"\0" * 65536)
        fh.flush()
        os.fsync(fh.fileno())
    assert info.value.errno == errno.ENOSPC
