"""The parts of the parallel first build (:mod:`kneesim.model.prebuild`), each run in a
child process of its own: ``build(name)`` compiles the part ``name`` into numba's cache."""

from __future__ import annotations

import numba
import numpy as np

from kneesim.model.assemble import BODY_ORDER, PATELLA_BODY_ORDER, Fixed, assemble
from kneesim.model.integrate import INTEGRATORS, SolverOptions, loop_arguments
from kneesim.model.kernel import (
    RightSide,
    _rhs,
    evaluate_address,
    evaluate_right_side,
    excitation_displacement,
)
from kneesim.model.knee import build_knee_model
from kneesim.model.record import _record_details, _record_poses, _record_quadriceps
from kneesim.model.state import kernel_state
from kneesim.parameters import load_parameter_set


def _models():
    """The default knee's two model shapes: femur and tibia, and with the patella, every
    body fixed (the mounts are data, not types, so these have the types of every
    exercise's models)."""
    params, profiles, _ = load_parameter_set()
    knee = build_knee_model(params, profiles)
    return [assemble(knee, {b: Fixed((0.0, 0.0, 0.0)) for b in bodies}, None, True)
            for bodies in (BODY_ORDER, PATELLA_BODY_ORDER)]  # fmt: skip


def _right_sides() -> None:
    """Compile the right-hand side of each model shape (with the contact search)."""
    for model in _models():
        evaluate_address(kernel_state(model.data, model.scratch()))


def _loops_and_records() -> None:
    """Compile the integrator loops, the record functions, the model record and the
    excitation, for the argument types :func:`kneesim.model.integrate.integrate`,
    :mod:`kneesim.model.record` and the nervous leg pass (a
    :class:`~kneesim.model.kernel.RightSide` whose addresses are never called here)."""
    typeof = numba.typeof
    times, states = np.zeros(1), np.zeros((1, 0))
    for model in _models():
        scratch = model.scratch()  # of one type for every model
        state = kernel_state(model.data, scratch)
        _record_poses.compile((typeof(state), typeof(times), typeof(states)))
    compiled = RightSide(0, 0, scratch.qdd, scratch.contact_wrench, True)
    arguments = tuple(typeof(a) for a in loop_arguments(compiled, 0.0, np.zeros(0), times,
                                                         SolverOptions()))  # fmt: skip
    for loop in INTEGRATORS.values():
        loop.compile(arguments)
    _rhs.compile((typeof(compiled), numba.float64, typeof(np.zeros(0))))
    evaluate_right_side.compile((typeof(compiled), numba.float64, typeof(np.zeros(0))))
    for record in (_record_details, _record_quadriceps):
        record.compile((typeof(compiled), typeof(scratch), typeof(times), typeof(states)))
    excitation_displacement.compile((typeof(times), numba.float64, numba.float64))


#: The parts by name (:data:`kneesim.model.prebuild.UNITS`).
PARTS = {"right-hand sides": _right_sides, "loops and records": _loops_and_records}


def build(name: str) -> None:
    """Compile the part ``name`` (:data:`PARTS`)."""
    PARTS[name]()
