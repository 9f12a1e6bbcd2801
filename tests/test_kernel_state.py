"""The compiled record of a model (KernelState) and the loops' call of the right-hand side
through its address (RightSide): identity, reference counts, one loop for every model type,
exceptions passed on."""

import sys

import numba
import numpy as np
import pytest

from kneesim.model.assemble import Fixed, Pinned, assemble
from kneesim.model.integrate import SolverOptions, integrate, integrate_samples
from kneesim.model.kernel import _evaluate, evaluate, evaluate_address, rhs, right_side
from kneesim.model.record import record_details
from kneesim.model.state import STATES_KEPT, kernel_state

SEATED = {"femur": Pinned((0.0, 0.0), (0.0, 0.0)), "tibia": Fixed((0.0, -0.4, 0.0))}
WITH_PATELLA = {"femur": Fixed((0.0, 0.0, 0.0)), "tibia": Fixed((0.0, -0.4, 0.0)),
                "patella": Fixed((0.05, 0.0, 0.0))}  # fmt: skip
SHORT = SolverOptions(rtol=1e-6, atol=1e-9)


@pytest.fixture(scope="module")
def model(knee):
    return assemble(knee, SEATED, None, True)


def test_a_pair_keeps_its_state_and_a_new_scratch_gets_its_own(model):
    scratch = model.scratch()
    state = kernel_state(model.data, scratch)
    assert kernel_state(model.data, scratch) is state
    other = kernel_state(model.data, model.scratch())
    assert other is not state and other.address != state.address
    compiled, held = right_side(model.data, scratch)
    assert held is state and compiled.state_at == state.address
    assert compiled.function_at == evaluate_address(state)


def test_only_the_last_pairs_are_kept(model):
    first = model.scratch()
    state = kernel_state(model.data, first)
    for _ in range(STATES_KEPT):
        kernel_state(model.data, model.scratch())
    assert kernel_state(model.data, first) is not state  # evicted, built again


def test_evaluations_leave_every_reference_count_as_it_was(model):
    # the right-hand side reads the record's arrays without references (borrowed_members);
    # an unbalanced count would grow or shrink with each call
    scratch = model.scratch()
    y = np.zeros(2)
    evaluate(model.data, scratch, 0.0, y)  # builds the state and its RightSide
    state = kernel_state(model.data, scratch)
    arrays = (model.data.body_mass, model.data.fibre_constants, scratch.qdd, scratch.pose)
    before = [sys.getrefcount(a) for a in arrays], state._meminfo.refcount
    for _ in range(1000):
        evaluate(model.data, scratch, 0.0, y)
        rhs(model.data, scratch, 0.0, y)
    integrate(model.data, scratch, 0.0, y, np.linspace(0.0, 0.01, 11)[1:], SHORT)
    record_details(model.data, scratch, np.zeros(3), np.zeros((3, 2)))
    assert ([sys.getrefcount(a) for a in arrays], state._meminfo.refcount) == before


def test_one_compiled_loop_serves_models_of_different_types(knee, model):
    three_bodies = assemble(knee, WITH_PATELLA, None, True)
    assert len(three_bodies.data.contact_law) > len(model.data.contact_law)  # another type
    two_scratch, three_scratch = model.scratch(), three_bodies.scratch()
    integrate(model.data, two_scratch, 0.0, np.zeros(2), np.array([1e-3]), SHORT)
    loops = len(integrate_samples.signatures)
    # every body fixed (no state): the loop evaluates the start and has nothing to step
    seg = integrate(three_bodies.data, three_scratch, 0.0, np.zeros(0), np.array([0.0]), SHORT)
    assert seg.ok and seg.n_rhs == 1
    assert len(integrate_samples.signatures) == loops  # the same loop
    two, three = (numba.typeof(kernel_state(m.data, s))
                  for m, s in ((model, two_scratch), (three_bodies, three_scratch)))  # fmt: skip
    assert two != three  # each with its own right-hand side
    assert {two, three} <= {signature[0] for signature in _evaluate.signatures}


def test_an_error_in_the_right_hand_side_reaches_the_caller_of_the_loop(model):
    # a zero slack length divides by zero in the fibre strain: numba raises
    # ZeroDivisionError inside the right-hand side, and the loop that called it through
    # its address must pass it on
    constants = model.data.fibre_constants.copy()
    constants[:, 0] = 0.0
    broken = model.data._replace(fibre_constants=constants)
    with pytest.raises(ZeroDivisionError):
        integrate(broken, model.scratch(), 0.0, np.zeros(2), np.array([1e-3]), SHORT)


@pytest.mark.parametrize("method", ["dopri5", "rosenbrock23", "ros34pw2"])
def test_a_model_without_a_free_coordinate_integrates_to_the_end(knee, method):
    # every body fixed: an empty state, whose step error is 0, not a division by its size
    fixed = assemble(knee, WITH_PATELLA, None, True)
    t_eval = np.linspace(0.0, 0.01, 11)[1:]
    seg = integrate(fixed.data, fixed.scratch(), 0.0, np.zeros(0), t_eval,
                    SolverOptions(method=method))  # fmt: skip
    assert seg.ok and seg.n_filled == len(t_eval) and seg.samples.shape == (len(t_eval), 0)
