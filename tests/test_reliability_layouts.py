"""Result files are checked against their format's layout before they are read.

For a real file of every format (a single run with time histories, a static result, a
nervous-leg sweep, a case-by-case sweep, a knee-extension sweep), each crafted damage
(an attribute or dataset missing or retyped, a run table of mismatched length, an index
beyond its coordinates, an axis longer than its dimension scale, a time series of another
length, a size beyond the stated limits) is refused by ``plot``, ``compare`` and
``--resume`` with one line naming the file (exit 2), never a traceback.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from kneesim.cli import app
from kneesim.errors import KneesimUserError
from kneesim.output.quasistatic_sweep_results import CASE_SWEEP_FORMAT
from kneesim.output.result_files import (
    EXTENSION_SWEEP_FORMAT,
    FORMAT_NAMES,
    RESULT_FORMATS,
    RUN_FORMAT,
    SWEEP_FORMAT,
    check_result_file,
)

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parent.parent
RUN_WITH_HISTORIES = """\
exercise: nervous_leg
ligament_model: elastic
excitation: {frequencies_hz: [40]}
steady_state: {max_duration_s: 0.1, min_periods: 1, samples_per_period: 20}
output: {save_histories: true}
"""
LAXITY_RUN = """\
exercise: laxity
ligament_model: elastic
laxity: {flexion_deg: 25, force_n: 134, steps: 3}
"""
EXTENSION_SWEEP = """\
exercise: knee_extension
knee_extension: {sample_interval_s: 0.01, max_duration_s: 0.3}
sweep:
  conditions: [{deficiencies: {ACL: 0.05}}]
  models: [elastic]
  execution: {workers: 1}
"""


def _kneesim(*args: str) -> None:
    """Run a command in this process (its compiled kernels are loaded once for all)."""
    result = CliRunner().invoke(app, list(args))
    assert result.exit_code == 0, result.output


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> dict[str, Path]:
    """One real file of every format (name -> path)."""
    d = tmp_path_factory.mktemp("layouts")
    (d / "run.yaml").write_text(RUN_WITH_HISTORIES)
    _kneesim("run", str(d / "run.yaml"), "-o", str(d / "run.h5"))
    (d / "static.yaml").write_text("exercise: static_equilibrium\n")
    _kneesim("run", str(d / "static.yaml"), "-o", str(d / "static.h5"))
    shutil.copy(ROOT / "tests/data/golden_sweep.h5", d / "sweep.h5")
    (d / "laxity.yaml").write_text(LAXITY_RUN)
    _kneesim("sweep", "--scenario", str(d / "laxity.yaml"), "-l", "ACL", "-s", "0,0.5",
             "--workers", "1", "-o", str(d / "cases.h5"))  # fmt: skip
    (d / "extension.yaml").write_text(EXTENSION_SWEEP)
    _kneesim("sweep", "--scenario", str(d / "extension.yaml"), "-o", str(d / "extension.h5"))
    return {p.stem: p for p in d.glob("*.h5")}


FORMATS = {"run": RUN_FORMAT, "static": RUN_FORMAT, "sweep": SWEEP_FORMAT,
           "cases": CASE_SWEEP_FORMAT, "extension": EXTENSION_SWEEP_FORMAT}  # fmt: skip


def test_every_format_is_covered():
    """Every result format has a real file here, and a name for messages (sensitivity and
    diagnosis files have names too; their own reader checks them)."""
    assert set(FORMATS.values()) == set(RESULT_FORMATS)
    assert set(RESULT_FORMATS) <= set(FORMAT_NAMES)


@pytest.mark.parametrize("name", sorted(FORMATS))
def test_real_files_pass(results, name):
    assert check_result_file(results[name]) == FORMATS[name]


def _replace(f: h5py.File, path: str, data) -> None:
    del f[path]
    f.create_dataset(path, data=data)


def _shorter_attached(f: h5py.File, path: str, scale: str) -> None:
    """``path`` rewritten one entry short, still attached to the dimension scale."""
    data = f[path][()]
    del f[path]
    f.create_dataset(path, data=data[:-1]).dims[0].attach_scale(f[scale])


def _first_group(f: h5py.File, *candidates: str) -> str:
    return next(g for g in candidates if g in f)


def _case_group(f: h5py.File) -> str:
    return _first_group(f, "laxity_sweep", "passive_flexion_sweep", "extension_sweep")


def _history_group(f: h5py.File) -> str:
    case = sorted(f["cases"])[0]
    return f"cases/{case}"


#: (file, damage name, damage, words the message must hold).
DAMAGES = [
    ("static", "no status", lambda f: f.attrs.__delitem__("status"), "'status' is missing"),
    ("static", "odd status", lambda f: f.attrs.__setitem__("status", "weird"), "not one of"),
    ("static", "numeric status", lambda f: f.attrs.__setitem__("status", 3), "wrong type"),
    ("static", "no exercise", lambda f: f.attrs.__delitem__("exercise"), "'exercise'"),
    ("static", "no scenario", lambda f: f.__delitem__("scenario"), "'scenario' is missing"),
    ("static", "scenario as numbers", lambda f: _replace(f, "scenario", np.zeros(3)),
     "not text"),
    ("static", "compound dataset", lambda f: f.create_dataset(
        "odd", data=np.zeros(2, dtype=[("a", "f8"), ("b", "i4")])), "holds dtype"),
    ("run", "series of another length", lambda f: _replace(
        f, f"{_history_group(f)}/pose/femur_position", np.zeros((3, 2))), "samples"),
    ("run", "huge time series", lambda f: (f.__delitem__(f"{_history_group(f)}/time"),
                                           f.create_dataset(f"{_history_group(f)}/time",
                                                            shape=(10**6,), dtype=float)),
     "more than the limit"),
    ("sweep", "no n_cases", lambda f: f.attrs.__delitem__("n_cases"), "'n_cases'"),
    ("sweep", "n_cases too large", lambda f: f.attrs.__setitem__("n_cases", 10**9),
     "outside"),
    ("sweep", "run table short", lambda f: _replace(f, "runs/relative_amplitude",
                                                    np.zeros(3)), "rows"),
    ("sweep", "grid of other shape", lambda f: _replace(f, "relative_amplitude",
                                                        np.zeros((1, 1, 1))), "shape"),
    ("sweep", "axis longer than its scale", lambda f: _shorter_attached(
        f, "runs/frequency", "runs/case"), "rows"),
    ("sweep", "scale mismatch", lambda f: _shorter_attached(f, "strength", "condition"),
     "dimension scale"),
    ("sweep", "frequency as text", lambda f: _replace(f, "frequency", np.array([b"a"])),
     "not number"),
    ("sweep", "no runs", lambda f: f.__delitem__("runs"), "'runs' is missing"),
    ("sweep", "too many frequencies", lambda f: _replace(f, "frequency", np.zeros(2000)),
     "more than the limit"),
    ("cases", "index beyond", lambda f: f[f"{_case_group(f)}/runs/condition_index"]
     .__setitem__(0, 99), "indexes beyond"),
    ("cases", "no sweep group", lambda f: f.move(_case_group(f), "elsewhere"), "sweep groups"),
    ("cases", "strength 1-D", lambda f: _replace(f, f"{_case_group(f)}/strength",
                                                 np.zeros(2)), "axes"),
    ("extension", "run table short", lambda f: _replace(f, "extension_sweep/runs/status",
                                                        np.array([b"ok"] * 9)), "rows"),
    ("extension", "no cases", lambda f: f.__delitem__("extension_sweep/cases"),
     "'extension_sweep/cases' is missing"),
]  # fmt: skip


@pytest.fixture(params=DAMAGES, ids=[f"{d[0]}: {d[1]}" for d in DAMAGES])
def damaged(request, results, tmp_path):
    name, _, damage, words = request.param
    path = tmp_path / f"{name}-damaged.h5"
    shutil.copy(results[name], path)
    with h5py.File(path, "a") as f:
        damage(f)
    return name, path, words


def test_damage_is_found_before_reading(damaged):
    _, path, words = damaged
    with pytest.raises(KneesimUserError) as info:
        check_result_file(path)
    message = str(info.value)
    assert message.startswith(str(path)) and words in message, message
    assert len(message) <= 300 and "\n" not in message


def _one_line_error(result, path: Path) -> None:
    assert result.exit_code == 2, result.output
    lines = [x for x in result.output.splitlines() if x.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), result.output
    assert path.name in lines[0]


def test_plot_and_compare_refuse_it(damaged, results):
    name, path, _ = damaged
    runner = CliRunner()
    _one_line_error(runner.invoke(app, ["plot", str(path), "-o", str(path.with_suffix(
        ".png"))]), path)  # fmt: skip
    _one_line_error(runner.invoke(app, ["compare", str(results[name]), str(path)]), path)


@pytest.mark.parametrize("damage", [d for d in DAMAGES if d[0] == "sweep"],
                         ids=[d[1] for d in DAMAGES if d[0] == "sweep"])
def test_resume_refuses_a_damaged_sweep(results, tmp_path, damage):
    _, _, hurt, _ = damage
    path = tmp_path / "sweep.h5"
    shutil.copy(results["sweep"], path)
    with h5py.File(path, "a") as f:
        hurt(f)
    result = CliRunner().invoke(app, ["sweep", "--scenario",
                                      str(ROOT / "tests/data/golden_sweep.yaml"), "--resume",
                                      "-o", str(path)])  # fmt: skip
    _one_line_error(result, path)
