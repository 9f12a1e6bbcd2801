"""kneesim from Python: every result as an xarray tree; runs and sweeps for notebooks.

::

    import kneesim
    tree = kneesim.run("scenarios/nervous_leg.yaml", output="results/nl.h5")
    tree["frequency_response"].ds.relative_amplitude.plot()

:func:`open_result` reads any kneesim file (single run of any exercise, sweep, case
history) into an :class:`xarray.DataTree` whose groups are the file's groups, with named
dimensions and coordinates (``docs/hdf5-layout.md``). :func:`run` and :func:`sweep` run
a scenario (a file or a mapping) as ``kneesim run`` and ``kneesim sweep`` do, write the
HDF5 file, and return it opened. Bad input raises :class:`kneesim.errors.KneesimUserError`
with the one-line message the command line prints.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import yaml

from kneesim.errors import KneesimUserError
from kneesim.output.hdf5 import has_format_any, output_lock
from kneesim.runner import run_scenario

__all__ = ["open_result", "run", "sweep"]

#: How errors name a scenario given as a mapping (it has no file of its own).
MAPPING_SOURCE = "scenario mapping"


def open_result(path: str | os.PathLike):
    """Read a kneesim result file into memory as an :class:`xarray.DataTree`.

    Parameters
    ----------
    path : path
        A file written by kneesim (``kneesim run``, ``kneesim sweep``, a case history).

    Returns
    -------
    xarray.DataTree
        One node per HDF5 group; ``tree.attrs`` holds the root attributes (format,
        exercise, status, provenance), ``tree["cases/case_000"].ds`` a case as a Dataset.
        The data are loaded and the file closed, so the file may be rewritten meanwhile.
    """
    import xarray as xr

    path = Path(path)
    if not path.is_file():
        raise KneesimUserError("result file not found", source=str(path))
    if not has_format_any(path):
        raise KneesimUserError("not a kneesim result file (no kneesim format attribute)",
                               source=str(path))  # fmt: skip
    return xr.DataTree.from_dict(_read_groups(path))


def _read_groups(path: Path, prefix: str = "") -> dict:
    """Every group of ``path`` as a loaded Dataset, by its path under ``prefix``.

    A case history stored in its own file (an HDF5 external link ``history`` in a sweep
    file) is read from that file and placed under the linking group.
    """
    import h5py
    import xarray as xr

    groups, links = ["/"], []

    def visit(name: str, link) -> None:
        if isinstance(link, h5py.ExternalLink):
            links.append((name, link.filename))
        elif isinstance(link, h5py.HardLink) and isinstance(f[name], h5py.Group):
            groups.append(name)

    with h5py.File(path, "r") as f:
        f.visititems_links(visit)
    out = {}
    for group in groups:
        with xr.open_dataset(path, group=group, engine="h5netcdf") as ds:
            out[f"{prefix}/{group.strip('/')}".rstrip("/") or "/"] = ds.load()
    for name, filename in links:
        target = path.parent / filename
        if target.is_file():
            out.update(_read_groups(target, f"{prefix}/{name}"))
    return out


@contextlib.contextmanager
def _scenario_file(scenario: str | os.PathLike | Mapping[str, Any]) -> Iterator[Path]:
    """The scenario as a file: a path as given; a mapping as a temporary YAML file in the
    current directory (so its relative paths are relative to the current directory)."""
    if not isinstance(scenario, Mapping):
        yield Path(scenario)
        return
    fd, name = tempfile.mkstemp(prefix=".kneesim-scenario-", suffix=".yaml", dir=Path.cwd())
    try:
        with os.fdopen(fd, "w") as handle:
            yaml.safe_dump(dict(scenario), handle, sort_keys=False)
        yield Path(name)
    except KneesimUserError as exc:  # name the mapping, not the temporary file
        if exc.source is not None and Path(name).name in exc.source:
            raise KneesimUserError(exc.detail, source=MAPPING_SOURCE, key=exc.key) from None
        raise
    finally:
        Path(name).unlink(missing_ok=True)


def run(scenario: str | os.PathLike | Mapping[str, Any], output: str | os.PathLike | None = None,
        force: bool = False):
    """Run a scenario (file or mapping, as ``kneesim run``) and return its result.

    Parameters
    ----------
    scenario : path or mapping
        A scenario file, or its content as a dictionary (``{"exercise": "drawer", ...}``).
    output : path, optional
        HDF5 file to write; default the scenario's ``output.path``.
    force : bool
        As ``kneesim run --force``: replace a kneesim result of another kind, run above
        the work limit.

    Returns
    -------
    xarray.DataTree
        The written file, as :func:`open_result` reads it.
    """
    from kneesim.study.preflight import check_run_output

    with _scenario_file(scenario) as path:
        out = check_run_output(path, Path(output) if output is not None else None, force)
        with output_lock(out):
            summary = run_scenario(path, out)
    return open_result(summary.output)


def sweep(scenario: str | os.PathLike | Mapping[str, Any] | None = None, *,
          output: str | os.PathLike | None = None, ligaments: list[str] | None = None,
          strengths: list[str] | None = None, frequencies_hz: list[float] | None = None,
          models: str | None = None, parameters: Mapping[str, list] | None = None,
          workers: int | None = None, resume: bool = False, force: bool = False):  # fmt: skip
    """Run a sweep (as ``kneesim sweep``) and return its file as a tree.

    Parameters
    ----------
    scenario : path or mapping, optional
        A sweep (or run) scenario; default the thesis nervous-leg sweep.
    output : path, optional
        HDF5 file; default the scenario's ``output.path``.
    ligaments, strengths, frequencies_hz, models
        Grid options as ``-l``, ``-s``, ``-f``, ``-m`` of ``kneesim sweep``.
    parameters : mapping, optional
        Swept keys as ``--sweep-param``: ``{"contact.tibiofemoral.stiffness_n_per_m2":
        [6e7, 1.2e8]}``; each key is one more dimension of the result, first in every
        grid array, so ``tree.ds.relative_amplitude.sel({key: 6e7})`` selects a value.
    workers : int, optional
        Worker processes (default all cores; 1: serial).
    resume, force : bool
        As ``--resume`` and ``--force``.

    Returns
    -------
    xarray.DataTree
        The sweep file: ``tree.ds.relative_amplitude`` is (condition, model, frequency).
    """
    from kneesim.study.preflight import check_sweep_output
    from kneesim.study.schema import SweepScenario, load_sweep_scenario, with_overrides
    from kneesim.study.sweep import ExecutionSettings, run_sweep

    with contextlib.ExitStack() as stack:
        if scenario is None:
            base, source = SweepScenario(), "kneesim.sweep()"
        else:
            path = stack.enter_context(_scenario_file(scenario))
            base, _ = load_sweep_scenario(path)
            source = str(path)
        sc = with_overrides(base, source, ligaments=ligaments, strengths=strengths,
                            frequencies_hz=frequencies_hz, models=models,
                            output=str(output) if output is not None else None,
                            sweep_parameters={k: list(v) for k, v in (parameters or {}).items()})
        out = check_sweep_output(sc, source, output, resume, force)
        with output_lock(out):
            summary = run_sweep(sc, source, out, execution=ExecutionSettings(workers=workers),
                                resume=resume)  # fmt: skip
    return open_result(summary.output)
