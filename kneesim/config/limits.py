"""How much work a scenario may ask for: list sizes and a work estimate, checked up front.

Two kinds of limit (all stated in ``docs/reliability.md``):

* **hard limits** on what a scenario may list (frequencies, displacements, table rows,
  sweep conditions and cases) and on the samples one case stores in memory; these are
  checked on the raw mapping before the schema builds anything, so a huge list costs
  nothing;
* a **work estimate**: the least number of integrator steps the command needs (each case
  runs its simulated time in steps no longer than ``solver.max_step_s``). Above
  :data:`MAX_ESTIMATED_STEPS` the command is refused unless ``--force`` is given.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from kneesim.config.inputs import MAX_TABLE_ROWS
from kneesim.errors import KneesimUserError

#: Most excitation frequencies of one scenario or sweep [-].
MAX_FREQUENCIES = 1000
#: Most drawer displacements [-] (listed, or max_displacement_mm / step_mm each way).
MAX_DISPLACEMENTS = 1001
#: Most ligament conditions of a sweep [-].
MAX_CONDITIONS = 1000
#: Most cases of a sweep (conditions x models x frequencies) [-].
MAX_SWEEP_CASES = 100_000
#: Most parameter overrides of a scenario [-].
MAX_OVERRIDES = 1000
#: Most output samples one case holds in memory [-] (a default nervous-leg case: 16,000).
MAX_SAMPLES_PER_CASE = 500_000
#: Most integrator steps a command may need without ``--force`` [-] (the default
#: nervous-leg scenario needs at least 48,000; a step costs about 10-50 microseconds).
MAX_ESTIMATED_STEPS = 50_000_000
DEFAULT_DRAWER_MAX_MM, DEFAULT_DRAWER_STEP_MM = 20.0, 2.0


def _length(data: Any, *keys: str) -> int:
    """Length of the list at ``data[k0][k1]...`` (0 if absent or not a list)."""
    for key in keys:
        if not isinstance(data, dict):
            return 0
        data = data.get(key)
    if isinstance(data, list | tuple | dict):
        return len(data)
    return 1 if isinstance(data, int | float) else 0


def _number(value: Any, default: float) -> float:
    try:
        number = float(value) if value is not None else default
    except (TypeError, ValueError, OverflowError):
        return default
    return number if math.isfinite(number) and number > 0 else default


def _check(count: int, limit: int, key: str, what: str) -> None:
    if count > limit:
        raise ValueError(f"{key}: {count} {what}, more than the limit of {limit}; "
                         "split the study into several files")  # fmt: skip


def check_list_sizes(data: Any) -> None:
    """Refuse lists that would drive too much work; ``ValueError`` names the key.

    Called on the raw scenario mapping before the schema validates it.
    """
    if not isinstance(data, dict):
        return
    n_freq = _length(data, "excitation", "frequencies_hz")
    _check(n_freq, MAX_FREQUENCIES, "excitation.frequencies_hz", "frequencies")
    _check(_length(data, "excitation", "amplitudes_m"), MAX_FREQUENCIES,
           "excitation.amplitudes_m", "amplitudes")  # fmt: skip
    _check(_length(data, "drawer", "displacements_mm"), MAX_DISPLACEMENTS,
           "drawer.displacements_mm", "displacements")  # fmt: skip
    drawer = data.get("drawer")
    if isinstance(drawer, dict) and drawer.get("displacements_mm") is None:
        max_mm = _number(drawer.get("max_displacement_mm"), DEFAULT_DRAWER_MAX_MM)
        step_mm = _number(drawer.get("step_mm"), DEFAULT_DRAWER_STEP_MM)
        _check(int(min(2 * max_mm / step_mm + 1, 1e18)), MAX_DISPLACEMENTS, "drawer.step_mm",
               "displacements")  # fmt: skip
    _check(_length(data, "knee_extension", "quadriceps_table"), MAX_TABLE_ROWS,
           "knee_extension.quadriceps_table", "rows")  # fmt: skip
    _check(_length(data, "parameters", "overrides"), MAX_OVERRIDES, "parameters.overrides",
           "overrides")  # fmt: skip
    n_cond = _length(data, "sweep", "conditions")
    _check(n_cond, MAX_CONDITIONS, "sweep.conditions", "conditions")
    n_models = max(_length(data, "sweep", "models"), 2)
    _check((n_cond + 1) * n_models * max(n_freq, 1), MAX_SWEEP_CASES, "sweep.conditions",
           "cases (conditions x models x frequencies)")  # fmt: skip


@dataclass(frozen=True)
class WorkEstimate:
    """Least integrator steps of a command and most samples one case stores."""

    steps: float
    samples_per_case: float
    cases: int


def nervous_leg_periods(frequency_hz: float, ramp_periods: float, max_duration_s: float) -> int:
    """Periods a nervous-leg case runs at most (``kneesim.exercises.nervous_leg``)."""
    period = 1.0 / frequency_hz
    return max(int(math.floor(max_duration_s / period)), int(math.ceil(ramp_periods)) + 1)


def estimate_work(scenario, n_runs: int = 1) -> WorkEstimate:
    """Work of a validated run scenario done ``n_runs`` times (conditions x models)."""
    solver = scenario.solver
    if scenario.exercise == "nervous_leg":
        ex, st = scenario.excitation, scenario.steady_state
        steps = samples = 0.0
        for f in ex.frequencies_hz:
            periods = nervous_leg_periods(f, ex.ramp_periods, st.max_duration_s)
            steps += periods / f / solver.max_step_s
            samples = max(samples, periods * st.samples_per_period)
        return WorkEstimate(steps * n_runs, samples, len(ex.frequencies_hz) * n_runs)
    if scenario.exercise == "knee_extension":
        block = scenario.knee_extension
        return WorkEstimate(block.max_duration_s / solver.max_step_s * n_runs,
                            block.max_duration_s / block.sample_interval_s, n_runs)  # fmt: skip
    return WorkEstimate(0.0, 0.0, n_runs)


def check_work(estimate: WorkEstimate, source: str, force: bool = False,
               keys: Iterable[str] = ("steady_state.max_duration_s", "solver.max_step_s")
               ) -> None:  # fmt: skip
    """Refuse a command whose work estimate is above the limits (see the module)."""
    if estimate.samples_per_case > MAX_SAMPLES_PER_CASE:
        raise KneesimUserError(
            f"a case would store {estimate.samples_per_case:.3g} samples, more than the limit "
            f"of {MAX_SAMPLES_PER_CASE}; lower samples_per_period, max_duration_s or raise "
            "sample_interval_s", source=source)  # fmt: skip
    if estimate.steps > MAX_ESTIMATED_STEPS and not force:
        raise KneesimUserError(
            f"the run needs at least {estimate.steps:.3g} integrator steps ({estimate.cases} "
            f"cases), more than {MAX_ESTIMATED_STEPS:.3g}; lower {' or '.join(keys)}, or add "
            "--force to run it anyway", source=source)  # fmt: skip


# --- wall-clock time limits (the watchdog of kneesim.study.worker) -------------------------

#: Wall-clock cost of one step of the work estimate [s]: docs/speed.md measures 0.77 s for
#: one simulated second of the viscoelastic nervous leg at 40 Hz (3,988 dopri5 steps), which
#: the estimate counts as 1,000 steps (``solver.max_step_s`` = 1 ms); rounded up.
STEP_COST_BOUND_S = 1e-3
#: Factor of a time limit over the expected cost [-]: room for a loaded, shared machine and
#: for step-size rejections the least-steps estimate does not count.
TIME_LIMIT_SAFETY_FACTOR = 10.0
#: Least time limit of a case or a run [s]: the seated equilibrium, the linearised modes and
#: loading the compiled kernels from numba's cache take a few seconds; this leaves a margin.
MIN_TIME_LIMIT_S = 120.0
#: Environment variable that replaces the default limit of every case (sweeps) and of a
#: whole run (``kneesim run``) [s]; ``0`` turns the watchdog off.
TIME_LIMIT_ENV = "KNEESIM_CASE_TIME_LIMIT_S"


def default_time_limit_s(expected_steps: float) -> float:
    """Default wall-clock limit of work expected to need ``expected_steps`` steps [s].

    ``max(MIN_TIME_LIMIT_S, TIME_LIMIT_SAFETY_FACTOR * STEP_COST_BOUND_S * steps)``: for the
    default nervous-leg case (4 s of simulated time in 1 ms steps: 4,000 steps) that is
    the floor, 120 s; a case of 60 s simulated time gets 600 s.
    """
    steps = expected_steps if math.isfinite(expected_steps) and expected_steps > 0 else 0.0
    return max(MIN_TIME_LIMIT_S, TIME_LIMIT_SAFETY_FACTOR * STEP_COST_BOUND_S * steps)


def configured_time_limit_s(environ: dict[str, str] | None = None) -> float | None:
    """The limit set by :data:`TIME_LIMIT_ENV` [s]: None if unset, ``inf`` if ``0`` (off).

    Raises
    ------
    KneesimUserError
        The value is not a non-negative finite number of seconds.
    """
    import os

    text = (os.environ if environ is None else environ).get(TIME_LIMIT_ENV, "").strip()
    if not text:
        return None
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not math.isfinite(value) or value < 0:
        raise KneesimUserError(f"{text[:40]!r} is not a time in seconds; give "
                               "a positive number, or 0 to turn the time limit off",
                               key=TIME_LIMIT_ENV)  # fmt: skip
    return math.inf if value == 0 else value


def time_limit_s(expected_steps: float, environ: dict[str, str] | None = None) -> float:
    """The limit of work expected to need ``expected_steps`` steps [s] (``inf``: none)."""
    configured = configured_time_limit_s(environ)
    return default_time_limit_s(expected_steps) if configured is None else configured
