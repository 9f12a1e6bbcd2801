"""Fuzz the input boundary: mutated scenario documents and command lines.

Every outcome must be a success, one user-error line with exit code 2 (at most 300
characters after ``error: ``), or a recorded failure with exit code 1 -- never an uncaught
exception (a traceback), a hang (a per-input time limit) or unbounded memory growth.
Documents that are accepted must carry only finite, in-range physical values.

The documents are mutations of the shipped scenarios (``scenarios/**/*.yaml``): keys
deleted, misspelt or added; values replaced by other types, extremes (NaN, infinity,
1e308, 1e-300, negative, zero), rich markup or long strings; parameter overrides of every
leaf of the default parameter set; file references to special files (a directory,
``/dev/zero``, a fifo, binary, Latin-1, huge or one-column CSV, ``/etc/passwd``-like text);
text-level changes (encodings, NUL bytes, deep nesting, alias bombs, huge lists,
truncation). Command lines combine the real commands with such files, damaged result
files and random option values, run in-process through the real Typer app.

``make test`` runs :data:`DEFAULT_DOCUMENTS` documents and :data:`DEFAULT_COMMANDS`
commands (about a minute, deterministic). More, for a soak run:

    KNEESIM_FUZZ_EXAMPLES=10000 .venv/bin/python -m pytest tests/test_fuzz.py

(``KNEESIM_FUZZ_COMMANDS`` sets the command count, default a tenth of the documents;
``KNEESIM_FUZZ_REPORT=path.json`` writes the outcome counts.)
"""

from __future__ import annotations

import copy
import json
import math
import os
import resource
import signal
import sys
import time
from collections import Counter
from contextlib import contextmanager
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from kneesim.cli import app
from kneesim.errors import MAX_MESSAGE_CHARS
from kneesim.parameters import DEFAULT_SET_NAME, data_path, parameter_set_path
from kneesim.study.interrupts import COMPILE_POLL_S, numba_compile_time

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parent.parent
SEEDS = sorted((ROOT / "scenarios").rglob("*.yaml"))
DEFAULT_DOCUMENTS, DEFAULT_COMMANDS = 300, 50
N_DOCUMENTS = int(os.environ.get("KNEESIM_FUZZ_EXAMPLES", DEFAULT_DOCUMENTS))
N_COMMANDS = int(os.environ.get("KNEESIM_FUZZ_COMMANDS",
                                max(DEFAULT_COMMANDS, N_DOCUMENTS // 10)))  # fmt: skip
#: Time limit per input [s]: validating any document takes well under a second.
DOCUMENT_TIMEOUT_S = 20.0
COMMAND_TIMEOUT_S = 60.0
#: Largest growth of the process's peak memory over the whole fuzz run [MB].
MAX_RSS_GROWTH_MB = 1500
FUZZ = settings(deadline=None, derandomize=True, database=None, print_blob=True,
                suppress_health_check=list(HealthCheck))  # fmt: skip


class Hang(Exception):
    """An input took longer than its time limit."""


@contextmanager
def time_limit(seconds: float):
    """Raise :class:`Hang` once the body has run ``seconds``, not counting the time numba
    spends compiling (a cold cache on a busy machine takes minutes), and never while numba
    compiles: an exception inside the compiler leaves the kernel unusable afterwards."""
    start = time.perf_counter()
    compiled_at_start, _ = numba_compile_time()

    def on_alarm(signum, frame):
        compiled_s, compiling = numba_compile_time()
        used = time.perf_counter() - start - (compiled_s - compiled_at_start)
        if compiling or used < seconds:
            signal.setitimer(signal.ITIMER_REAL, COMPILE_POLL_S if compiling else seconds - used)
            return
        raise Hang(f"no outcome within {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def _leaves(node, prefix=""):
    """Dotted paths of the scalar and short-list leaves of a parameter mapping."""
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _leaves(value, f"{prefix}{key}.")
    elif prefix:
        yield prefix[:-1], node


PARAMETER_LEAVES = sorted((k, v) for k, v in _leaves(
    yaml.safe_load(parameter_set_path(DEFAULT_SET_NAME).read_text())) if not isinstance(v, str))
SEED_DOCS = [(p.name, yaml.safe_load(p.read_text())) for p in SEEDS]

EXTREMES = [0, -1, 1e-300, -1e-300, 1e308, -1e308, 1e-9, 1e12, 1e18, 1e30, math.nan, math.inf,
            -math.inf, 2**63, -(2**63), 10**400]  # fmt: skip
#: Factors applied to a parameter's default value: plausible changes and extremes.
SCALES = [0.5, 0.9, 1.1, 2.0, *EXTREMES]
TEXTS = ["[/x]", "[bold red]x", "5%", "150%", "-5%", "ACL", "both", "elastic", "\x00", "é",
         "a" * 5000, "", " ", "1e308", "nan", "{", "*x", "&x", "%"]  # fmt: skip
scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**30, 10**30),
                    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from(EXTREMES),
                    st.text(max_size=12), st.sampled_from(TEXTS))  # fmt: skip
values = st.one_of(scalars, st.lists(scalars, max_size=5),
                   st.dictionaries(st.text(max_size=6), scalars, max_size=3),
                   st.sampled_from([[1.0, 2.0], [0.4, 1e308], [-1, 0, 0, 0], [0.5, 0.5], [],
                                    [[0, 500], [90]], {"ACL": 0.05}]),
                   ).map(copy.deepcopy)  # a later mutation must not edit a shared example


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """Special files the documents and command lines point at."""
    d = tmp_path_factory.mktemp("fuzzfiles")
    out = {"directory": d, "missing": d / "missing.csv", "dev_zero": Path("/dev/zero"),
           "dev_null": Path("/dev/null")}  # fmt: skip
    (d / "passwd").write_text("root:SECRET:0:0:root:/root:/bin/bash\n")
    out["passwd"] = d / "passwd"
    (d / "latin1.csv").write_bytes("flexion_deg,force_n\n0,1\n90,2 \xe9\n".encode("latin-1"))
    out["latin1"] = d / "latin1.csv"
    (d / "binary.csv").write_bytes(bytes(range(256)) * 4)
    out["binary"] = d / "binary.csv"
    (d / "onecol.csv").write_text("flexion_deg\n0\n90\n")
    out["onecol"] = d / "onecol.csv"
    rows = "\n".join(f"{k * 1e-3:.6f},{k}" for k in range(200_000))
    (d / "manyrows.csv").write_text("flexion_deg,force_n\n" + rows + "\n")
    out["manyrows"] = d / "manyrows.csv"
    (d / "huge.csv").write_bytes(b"flexion_deg,force_n\n" + b"1,2\n" * 1_500_000)
    out["huge"] = d / "huge.csv"
    (d / "good.csv").write_text("flexion_deg,force_n\n0,100\n90,50\n")
    out["good"] = d / "good.csv"
    fifo = d / "fifo.csv"
    os.mkfifo(fifo)
    out["fifo"] = fifo
    (d / "markup[").mkdir()
    (d / "markup[" / "x][bold].csv").write_text("flexion_deg,force_n\n0,1\n90,2\n")
    out["markup"] = d / "markup[" / "x][bold].csv"
    out["long"] = d / ("x" * 300)
    return out


FILE_KEYS = ["knee_extension.quadriceps_csv", "parameters.file", "parameters.overrides"]


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _paths(value, (*prefix, key))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield from _paths(value, (*prefix, i))


def _set(doc, path, value):
    node = doc
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value


def _mutate_tree(data, doc, files):
    """One structural or value mutation of ``doc`` (in place)."""
    paths = [p for p in _paths(doc) if p]
    op = data.draw(st.sampled_from(["replace", "delete", "add", "rename", "wrap", "override",
                                    "override", "file", "frequencies"]))  # fmt: skip
    if op == "override":
        key, value = data.draw(st.sampled_from(PARAMETER_LEAVES))
        new = data.draw(st.one_of(values, st.sampled_from(SCALES).map(
            lambda f, v=value: _scaled(v, f))))  # fmt: skip
        if not isinstance(doc.get("parameters"), dict):
            doc["parameters"] = {}
        if not isinstance(doc["parameters"].get("overrides"), dict):
            doc["parameters"]["overrides"] = {}
        doc["parameters"]["overrides"][key] = new
        return
    if op == "file":
        target = str(files[data.draw(st.sampled_from(sorted(files)))])
        key = data.draw(st.sampled_from(FILE_KEYS))
        if key == "parameters.overrides":
            sub = data.draw(st.sampled_from(["quadriceps.force_table", "bone_profiles"]))
            doc["parameters"] = {"overrides": {sub: target}}
        else:
            block, name = key.split(".")
            doc[block] = {name: target}
        return
    if op == "frequencies":
        n = data.draw(st.sampled_from([0, 1, 999, 1001, 5000]))
        doc["excitation"] = {"frequencies_hz": [20.0] * n}
        return
    if not paths:
        doc[data.draw(st.text(max_size=8))] = data.draw(values)
        return
    path = data.draw(st.sampled_from(paths))
    parent = doc
    for key in path[:-1]:
        parent = parent[key]
    if op == "replace":
        parent[path[-1]] = data.draw(values)
    elif op == "delete":
        del parent[path[-1]]
    elif op == "wrap":
        parent[path[-1]] = [parent[path[-1]]]
    elif isinstance(parent, dict):
        if op == "add":
            parent[data.draw(st.text(min_size=1, max_size=10))] = data.draw(values)
        else:  # rename: a typo of the key
            parent[f"{path[-1]}x"] = parent.pop(path[-1])


def _scaled(value, factor):
    if isinstance(value, bool):
        return factor
    if isinstance(value, int | float):
        try:
            return value * factor
        except OverflowError:
            return factor
    if isinstance(value, list):
        return [_scaled(v, factor) for v in value]
    return factor


def _render(data, doc) -> bytes:
    """YAML text of ``doc`` with an optional text-level mutation."""
    try:
        text = yaml.safe_dump(doc, sort_keys=False, allow_unicode=True)
    except (yaml.YAMLError, OverflowError, ValueError):
        text = "exercise: nervous_leg\n"
    op = data.draw(st.sampled_from(["none"] * 6 + ["latin1", "nul", "bom", "deep", "bomb",
                                                   "truncate", "duplicate", "bytes", "tabs",
                                                   "bigint", "anchor"]))  # fmt: skip
    if op == "latin1":
        return (text + "description: café\n").encode("latin-1", errors="replace")
    if op == "nul":
        return text.encode() + b"\x00"
    if op == "bom":
        return "\ufeff".encode() + text.encode()
    if op == "deep":
        depth = data.draw(st.sampled_from([10, 31, 33, 200, 5000]))
        return (text + "excitation: " + "[" * depth + "]" * depth + "\n").encode()
    if op == "bomb":
        lines = ["z0: &z0 [x, x, x, x, x, x, x, x, x, x]"]
        lines += [f"z{i}: &z{i} [{', '.join([f'*z{i - 1}'] * 10)}]" for i in range(1, 9)]
        return ("\n".join(lines) + "\n" + text).encode()
    if op == "truncate":
        cut = data.draw(st.integers(0, max(len(text) - 1, 0)))
        return text[:cut].encode()
    if op == "duplicate":
        return (text + text).encode()
    if op == "bytes":
        return data.draw(st.binary(max_size=200))
    if op == "tabs":
        return text.replace("  ", "\t").encode()
    if op == "bigint":
        return (text + "knee: {flexion_deg: " + "9" * 5000 + "}\n").encode()
    return ("x: &a [1, *a]\n" + text).encode()  # anchor: a recursive alias


def classify(result) -> str:
    """``ok``, ``user error``, ``usage error`` or ``failure`` (exit 1); else a defect."""
    exc = result.exception
    if exc is not None and not isinstance(exc, SystemExit):
        raise AssertionError(f"uncaught {type(exc).__name__}: {exc}") from exc
    if result.exit_code == 0:
        return "ok"
    lines = [ln for ln in result.output.splitlines() if ln.strip()]
    if result.exit_code == 2 and lines and lines[0].startswith("Usage: "):
        # Click's own report of a malformed command line (unknown option, a value that is
        # not a number): a usage block, exit code 2, no traceback
        assert "Traceback" not in result.output
        return "usage error"
    if result.exit_code == 2:
        # one line per error: `validate` lists every error of a file, then their count
        errors = [ln for ln in lines if ln.startswith("error: ")]
        assert errors, result.output[-2000:]
        if len(errors) > 1:
            assert lines[-1].endswith(f": {len(errors)} errors"), result.output[-2000:]
        for line in errors:
            assert len(line) <= MAX_MESSAGE_CHARS + len("error: "), line
            assert "SECRET" not in line
        assert "Traceback" not in result.output
        return "user error"
    assert result.exit_code == 1, (result.exit_code, result.output[-2000:])
    assert "Traceback" not in result.output
    return "failure"


def _finite_physics(path: Path) -> None:
    """An accepted document's resolved parameter set is finite and positive where physical."""
    from kneesim.exercises.base import resolve_parameter_file
    from kneesim.exercises.registry import load_scenario
    from kneesim.parameters import load_parameter_set
    from kneesim.study.schema import is_sweep_file

    if is_sweep_file(path):
        return
    scenario, _ = load_scenario(path)
    params, _, _ = load_parameter_set(resolve_parameter_file(scenario, path),
                                      scenario.parameters.overrides, source=str(path))
    for key, value in _leaves(params.model_dump(mode="python")):
        for v in np.ravel(np.asarray(value, dtype=object)):
            if isinstance(v, float | int) and not isinstance(v, bool):
                assert math.isfinite(v), (key, v)
                if key.endswith(("mass_kg", "stiffness_n", "slack_length_m", "height_m",
                                 "stiffness_n_per_m2", "thickness_m")):  # fmt: skip
                    assert v > 0, (key, v)


OUTCOMES: Counter = Counter()
START_RSS_KB = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def _rss_growth_mb() -> float:
    return (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - START_RSS_KB) / 1024


def record(outcome: str) -> None:
    """Count an outcome; with KNEESIM_FUZZ_REPORT, rewrite the report every 100 inputs."""
    OUTCOMES[outcome] += 1
    target = os.environ.get("KNEESIM_FUZZ_REPORT")
    if target and sum(OUTCOMES.values()) % 100 == 0:
        write_report(target)


def write_report(target: str) -> None:
    Path(target).write_text(json.dumps({**OUTCOMES, "rss_growth_mb": _rss_growth_mb()},
                                       indent=2))  # fmt: skip


@pytest.fixture(scope="module", autouse=True)
def report():
    yield
    if os.environ.get("KNEESIM_FUZZ_REPORT"):
        write_report(os.environ["KNEESIM_FUZZ_REPORT"])
    assert _rss_growth_mb() < MAX_RSS_GROWTH_MB


def test_the_hang_guard_waits_for_numba_and_then_fires(monkeypatch):
    """Time in numba's compiler (a cold cache) is not a hang; time after it is."""
    limit_s = 0.2
    compiling = {"now": True, "spent_s": 0.0}
    monkeypatch.setattr(sys.modules[__name__], "numba_compile_time",
                        lambda: (compiling["spent_s"], compiling["now"]))  # fmt: skip
    with time_limit(limit_s):
        time.sleep(3 * limit_s)  # "compiling" all along: no Hang
        compiling.update(now=False, spent_s=3 * limit_s)
    with pytest.raises(Hang), time_limit(limit_s):
        time.sleep(10 * limit_s)


def test_fuzzed_documents_through_validate(files, tmp_path_factory):
    folder = tmp_path_factory.mktemp("docs")
    runner = CliRunner()

    @settings(FUZZ, max_examples=N_DOCUMENTS)
    @given(st.data())
    def check(data):
        name, seed = data.draw(st.sampled_from(SEED_DOCS))
        doc = json.loads(json.dumps(seed))
        for _ in range(data.draw(st.integers(1, 3))):
            _mutate_tree(data, doc, files)
        path = folder / name
        path.write_bytes(_render(data, doc))
        try:
            with time_limit(DOCUMENT_TIMEOUT_S):
                outcome = classify(runner.invoke(app, ["validate", str(path)]))
                if outcome == "ok":
                    _finite_physics(path)
        except Hang:
            record("documents: hang")
            raise
        record(f"documents: {outcome}")

    check()


def _damaged_results(folder: Path, static: Path) -> list[Path]:
    """Kneesim-format HDF5 files with a dataset or attribute missing, retyped or huge."""
    out = []
    variants = {"no_scenario": lambda f: f.__delitem__("scenario"),
                "no_status": lambda f: f.attrs.__delitem__("status"),
                "no_equilibrium": lambda f: f.__delitem__("equilibrium"),
                "bad_pose": lambda f: (f["equilibrium"].__delitem__("femur_position"),
                                       f["equilibrium"].create_dataset("femur_position",
                                                                       data="text")),
                "huge": lambda f: f.create_dataset("cases/case_000/time", shape=(10**10,),
                                                   dtype=float, chunks=(1000,)),
                "sweep_format": lambda f: f.attrs.__setitem__("format", "kneesim-sweep"),
                "ext_format": lambda f: f.attrs.__setitem__("format",
                                                            "kneesim-extension-sweep"),
                "bytes_format": lambda f: f.attrs.__setitem__("format", np.bytes_(b"\xff"))}
    for name, damage in variants.items():
        path = folder / f"{name}.h5"
        path.write_bytes(static.read_bytes())
        with h5py.File(path, "a") as f:
            damage(f)
        out.append(path)
    return out


def _replaced(f, name: str, data) -> None:
    del f[name]
    f.create_dataset(name, data=data)


def _damaged_sweeps(folder: Path, sweep: Path) -> list[Path]:
    """Nervous-leg sweep files whose layout is broken (see tests/test_reliability_layouts.py
    for every format)."""
    variants = {"sweep_no_n_cases": lambda f: f.attrs.__delitem__("n_cases"),
                "sweep_short_runs": lambda f: _replaced(f, "runs/relative_amplitude",
                                                        np.zeros(2)),
                "sweep_bad_grid": lambda f: _replaced(f, "relative_amplitude",
                                                      np.zeros((1, 1, 1))),
                "sweep_text_frequency": lambda f: _replaced(f, "frequency",
                                                            np.array([b"x"])),
                "sweep_no_runs": lambda f: f.__delitem__("runs")}  # fmt: skip
    out = []
    for name, damage in variants.items():
        path = folder / f"{name}.h5"
        path.write_bytes(sweep.read_bytes())
        with h5py.File(path, "a") as f:
            damage(f)
        out.append(path)
    return out


@pytest.fixture(scope="module")
def command_files(files, tmp_path_factory):
    d = tmp_path_factory.mktemp("commands")
    static = d / "static.yaml"
    static.write_text(f"exercise: static_equilibrium\noutput: {{path: {d / 'static.h5'}}}\n")
    result = CliRunner().invoke(app, ["run", str(static)])
    assert result.exit_code == 0, result.output
    nervous = d / "nervous.yaml"
    nervous.write_text("exercise: nervous_leg\nligament_model: elastic\nexcitation: "
                       "{frequencies_hz: [40]}\nsteady_state: {max_duration_s: 0.1, "
                       "min_periods: 1}\n"
                       f"output: {{path: {d / 'nervous.h5'}}}\n")  # fmt: skip
    curves = d / "curves.csv"  # a copy: a split writes its fibre curves beside the input
    curves.write_bytes(data_path("acl_rate_curves.csv").read_bytes())
    paths = {**{k: str(v) for k, v in files.items()}, "static_yaml": str(static),
             "static_h5": str(d / "static.h5"), "nervous_yaml": str(nervous),
             "new_h5": str(d / "new.h5"), "new_png": str(d / "new.png"),
             "curves": str(curves)}  # fmt: skip
    for p in _damaged_results(d, d / "static.h5"):
        paths[p.stem] = str(p)
    for p in _damaged_sweeps(d, ROOT / "tests/data/golden_sweep.h5"):
        paths[p.stem] = str(p)
    return paths


NUMBERS = st.one_of(st.sampled_from(["nan", "inf", "-inf", "-1", "0", "1e-3", "1e308", "abc",
                                     "[/x]", "", "1,2", "5:40:2.5", "5:inf:1", "0:1000:1e-9",
                                     "20", "2%", "150%"]),
                    st.floats(allow_nan=True).map(repr))  # fmt: skip


#: Keys for --set and --sweep-param: scenario and parameter keys, a grid dimension, nonsense.
OVERRIDE_KEYS = st.sampled_from(["knee.flexion_deg", "contact.tibiofemoral.stiffness_n_per_m2",
                                 "body.mass_kg", "excitation.frequencies_hz", "nope.x", "",
                                 "[/x]"])  # fmt: skip


@st.composite
def command_lines(draw, paths):
    path = st.sampled_from(sorted(paths)).map(paths.__getitem__)
    command = draw(st.sampled_from(["validate", "run", "compare", "plot", "fit-viscoelastic",
                                    "sweep", "modes", "schema", "report", "diagnose"]))  # fmt: skip
    args = [command]
    if command in ("validate", "run", "plot", "fit-viscoelastic", "report", "diagnose"):
        args.append(draw(path))
    if command in ("validate", "run", "sweep") and draw(st.booleans()):
        args += ["--set", f"{draw(OVERRIDE_KEYS)}={draw(NUMBERS)}"]
    if command == "sweep" and draw(st.booleans()):
        values = ",".join(draw(st.lists(NUMBERS, min_size=1, max_size=3)))
        args += ["--sweep-param", f"{draw(OVERRIDE_KEYS)}={values}"]
    if command == "report":
        args += ["-o", draw(path)]
    if command == "diagnose":
        args += ["--results", draw(path), "--noise", draw(NUMBERS)]
    if command == "compare":
        args += [draw(path), draw(path)]
        for option in ("--rtol", "--atol"):
            if draw(st.booleans()):
                args += [option, draw(NUMBERS)]
    if command in ("run", "plot", "sweep", "fit-viscoelastic") and draw(st.booleans()):
        args += ["-o", draw(path)]
    if command in ("sweep", "modes"):
        args += ["--no-reference", "-j", "1", "-f", draw(NUMBERS)]
        if draw(st.booleans()):
            args += ["-l", draw(st.sampled_from(["ACL", "PCL", "XYZ", "[/x]"])),
                     "-s", draw(NUMBERS)]  # fmt: skip
        if draw(st.booleans()):
            args += ["--scenario", draw(path)]
        args += ["-m", draw(st.sampled_from(["elastic", "both", "nope"]))]
    if command == "sweep":
        args += draw(st.lists(st.sampled_from(["--resume", "--force"]), max_size=2))
        if draw(st.booleans()):
            args += ["-c", draw(st.sampled_from(["ACL=0.05,MCL=0", "ACL=abc", "=", "ACL",
                                                 "ACL=0.5,ACL=0", "XYZ=0", "[/x]=1"]))]  # fmt: skip
    if command == "run" and draw(st.booleans()):
        args.append("--force")
    if command == "fit-viscoelastic" and draw(st.booleans()):
        args += ["--split", draw(st.sampled_from(["ACL", "MCL", "LCL"])), "--fibre-forces",
                 draw(path)]  # fmt: skip
    if command == "schema" and draw(st.booleans()):
        args.append("--sweep")
    return args


def test_fuzzed_command_lines(command_files):
    runner = CliRunner()
    slow = {"nervous_yaml", "static_yaml"}  # runs that really simulate: sweeps stay small

    @settings(FUZZ, max_examples=N_COMMANDS)
    @given(command_lines(command_files))
    def check(args):
        if args[0] in ("sweep", "modes") and "--scenario" not in args:
            args = [*args, "--scenario", command_files["nervous_yaml"]]
        if args[0] == "sweep" and any(a in slow for a in args):
            args = [*args, "-o", command_files["new_h5"]]
        try:
            with time_limit(COMMAND_TIMEOUT_S):
                outcome = classify(runner.invoke(app, args))
        except Hang:
            record("commands: hang")
            raise
        record(f"commands: {outcome}")

    check()
