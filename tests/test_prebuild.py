"""The parallel build of the kernels at first use (``kneesim.model.prebuild``)."""

import os
import subprocess
import sys

import pytest

from kneesim.model import prebuild

#: A first use: the seated equilibrium, a short nervous leg with each integrator (with its
#: details recorded) and the start of a knee extension, then the compilations it needed:
#: specialisations numba did not find in its cache, by function.
FIRST_USE = """
import sys
import numba
from kneesim.exercises.knee_extension import (KneeExtensionSettings, knee_extension_model,
    run_knee_extension, solve_extension_equilibrium)
from kneesim.exercises.nervous_leg import NervousLegSettings, nervous_leg_model, run_nervous_leg
from kneesim.exercises.seated import solve_seated_equilibrium
from kneesim.model.integrate import SolverOptions
from kneesim.model.knee import build_knee_model, resolve_strengths
from kneesim.parameters import load_parameter_set

params, profiles, _ = load_parameter_set()
knee = build_knee_model(params, profiles)
strengths = resolve_strengths({})
eq = solve_seated_equilibrium(knee, strengths)
settings = NervousLegSettings(40.0, 1e-4, max_duration_s=0.05, min_periods=1)
for method in ("dopri5", "rosenbrock23", "ros34pw2"):
    run_nervous_leg(nervous_leg_model(knee, strengths, True, eq, settings), eq, settings,
                    SolverOptions(method=method))
extension = KneeExtensionSettings(max_duration_s=0.02)
start = solve_extension_equilibrium(knee, strengths, extension)
run_knee_extension(knee_extension_model(knee, strengths, True, start, extension), start,
                   extension, SolverOptions())
missed = sorted(
    f"{name}.{attr}" for name, module in list(sys.modules.items()) if name.startswith("kneesim")
    for attr, value in vars(module).items()
    if isinstance(value, numba.core.dispatcher.Dispatcher) and value.stats.cache_misses
)
print("compiled:", " ".join(missed) or "nothing")
"""


def _python(code: str, env: dict) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                          check=True)  # fmt: skip


@pytest.mark.slow
def test_after_the_parallel_build_a_first_use_compiles_nothing(tmp_path):
    """A process that finds no built kernels builds them in child processes (the marker says
    so, with no failure); a first use afterwards (both model shapes, every integrator)
    loads every kernel it runs from the cache. With one kernel's cache files removed, the
    same first use compiles that one."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    env.pop(prebuild.ENVIRONMENT, None)
    code = ("from kneesim.model.prebuild import MARKER, cache_directory, ensure_built; "
            "ensure_built(); print((cache_directory() / MARKER).read_text())")  # fmt: skip
    marker = _python(code, env).stdout.strip()
    assert marker.startswith("built in ") and "\n" not in marker, marker  # no failure
    env[prebuild.ENVIRONMENT] = "0"
    assert _python(FIRST_USE, env).stdout.strip() == "compiled: nothing"
    removed = list((tmp_path / "cache").rglob("kernel.excitation_displacement-*"))
    assert removed
    for path in removed:
        path.unlink()
    assert _python(FIRST_USE, env).stdout.strip() == (
        "compiled: kneesim.exercises.nervous_leg.excitation_displacement "
        "kneesim.model.kernel.excitation_displacement")  # one function, imported twice


def _no_children(*args, **kwargs):
    raise AssertionError("no build process may start")


@pytest.mark.parametrize("setup", ["disabled", "marked", "one core", "checked before"])
def test_no_build_when_disabled_marked_on_one_core_or_checked(setup, tmp_path, monkeypatch):
    monkeypatch.setattr(prebuild.subprocess, "Popen", _no_children)
    monkeypatch.setattr(prebuild, "cache_directory", lambda: tmp_path)
    monkeypatch.setattr(prebuild, "_checked", setup == "checked before")
    monkeypatch.setattr(prebuild.os, "cpu_count", lambda: 1 if setup == "one core" else 2)
    monkeypatch.setenv(prebuild.ENVIRONMENT, "0" if setup == "disabled" else "1")
    if setup == "marked":
        (tmp_path / prebuild.MARKER).write_text("built in 30.0 s by 2 processes\n")
    prebuild.ensure_built()
    assert prebuild._checked


def test_a_failed_part_is_recorded_and_the_build_is_not_repeated(tmp_path, monkeypatch):
    """A part whose process fails is named in the marker (and logged); the marker stops
    the next process from building again, so what failed is compiled at its first call."""
    monkeypatch.setattr(prebuild, "cache_directory", lambda: tmp_path)
    monkeypatch.setattr(prebuild, "UNITS", ("no such part",))
    monkeypatch.setattr(prebuild, "_checked", False)
    monkeypatch.setenv(prebuild.ENVIRONMENT, "1")
    monkeypatch.setattr(prebuild.os, "cpu_count", lambda: 2)
    prebuild.ensure_built()
    text = (tmp_path / prebuild.MARKER).read_text()
    assert "no such part: exit 1: KeyError: 'no such part'" in text
    monkeypatch.setattr(prebuild.subprocess, "Popen", _no_children)
    monkeypatch.setattr(prebuild, "_checked", False)
    prebuild.ensure_built()  # marked: no second build
