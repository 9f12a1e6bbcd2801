"""Where the cold start goes: numba's compilations of a first use, without a cache.

Runs the first-use workload of ``benchmarks/run_benchmarks.py`` (``COMPILE_SNIPPET``:
import, build the default knee, seated equilibrium, 0.05 s of the nervous leg with dopri5
and rosenbrock23, then with ros34pw2) in this process with a fresh, empty
``NUMBA_CACHE_DIR``, and records numba's compiler events (``numba.core.event``):

* ``numba:compile``: one per compiled specialisation (a function and its argument types);
  nested when a function compiles the functions it calls.
* ``numba:run_pass``: each compiler pass (type inference, inlining, lowering, ...).
* ``numba:llvm_lock``: held while LLVM works (optimisation and machine-code generation).

Each span of time is given to the innermost specialisation being compiled, so the rows add
up to the total compile time: its own front end (numba's passes less LLVM) and its own LLVM
time. Usage: ``python benchmarks/compile_profile.py [--top N]``; the figures go to stdout.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path


def _recorder_class():
    """A ``numba.core.event.Listener`` that keeps the events (numba imported on demand)."""
    from numba.core import event

    class Recorder(event.Listener):
        """Start and end times of numba's compile, pass and LLVM events, in order."""

        def __init__(self):
            self.events: list[tuple[float, str, bool, str]] = []

        def on_start(self, ev):
            self.events.append((time.perf_counter(), ev.kind, True, _label(ev)))

        def on_end(self, ev):
            self.events.append((time.perf_counter(), ev.kind, False, _label(ev)))

    return Recorder


def _label(event) -> str:
    """A compile event's function and argument types, a pass event's pass name."""
    data = event.data or {}
    if event.kind == "numba:compile":
        dispatcher = data["dispatcher"]
        args = ", ".join(str(a)[:24] for a in data["args"])
        return f"{dispatcher.py_func.__module__}.{dispatcher.py_func.__qualname__}({args})"
    if event.kind == "numba:run_pass":
        return data["name"].split(" [")[0]
    return ""


def attribute(events):
    """Exclusive seconds per specialisation (``total``, ``llvm``) and per compiler pass.

    Time between two consecutive events belongs to the innermost open compile; it is LLVM
    time while the LLVM lock is held, and belongs to the innermost open pass.
    """
    per_function = defaultdict(lambda: {"total": 0.0, "llvm": 0.0, "count": 0})
    per_pass = defaultdict(float)
    compiles: list[str] = []
    passes: list[str] = []
    llvm_depth = 0
    previous = None
    for stamp, kind, start, label in events:
        if previous is not None and compiles:
            span = stamp - previous
            row = per_function[compiles[-1]]
            row["total"] += span
            if llvm_depth:
                row["llvm"] += span
            per_pass[("LLVM in " if llvm_depth else "") + (passes[-1] if passes else "-")] += span
        previous = stamp
        if kind == "numba:compile":
            if start:
                compiles.append(label)
                per_function[label]["count"] += 1
            else:
                compiles.pop()
        elif kind == "numba:run_pass":
            passes.append(label) if start else passes.pop()
        elif kind == "numba:llvm_lock":
            llvm_depth += 1 if start else -1
    return per_function, per_pass


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--top", type=int, default=40, help="specialisations to list")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as cache:
        os.environ["NUMBA_CACHE_DIR"] = cache
        from numba.core import event

        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from run_benchmarks import COMPILE_SNIPPET

        recorder = _recorder_class()()
        kinds = ("numba:compile", "numba:run_pass", "numba:llvm_lock")
        for kind in kinds:
            event.register(kind, recorder)
        t0 = time.perf_counter()
        exec(COMPILE_SNIPPET, {"__name__": "first_use"})
        wall = time.perf_counter() - t0
        for kind in kinds:
            event.unregister(kind, recorder)
        n_files = sum(1 for p in Path(cache).rglob("*.nbi"))
    per_function, per_pass = attribute(recorder.events)
    total = sum(r["total"] for r in per_function.values())
    llvm = sum(r["llvm"] for r in per_function.values())
    print(
        f"workload wall time {wall:.1f} s; compiling {total:.1f} s "
        f"(front end {total - llvm:.1f} s, LLVM {llvm:.1f} s); "
        f"{len(per_function)} specialisations compiled, {n_files} cache index files"
    )
    print(f"\n{'own s':>7} {'LLVM s':>7} {'front s':>7}  specialisation")
    rows = sorted(per_function.items(), key=lambda kv: -kv[1]["total"])
    for label, row in rows[: args.top]:
        print(f"{row['total']:7.2f} {row['llvm']:7.2f} {row['total'] - row['llvm']:7.2f}  {label}")
    print(f"\n{'s':>7}  compiler pass (exclusive of nested compiles)")
    for name, seconds in sorted(per_pass.items(), key=lambda kv: -kv[1])[:20]:
        print(f"{seconds:7.2f}  {name}")


if __name__ == "__main__":
    main()
