"""Detail outputs (poses, fibre and contact quantities, pin reactions) along a trajectory."""

from __future__ import annotations

import numba
import numpy as np

from kneesim.model.kernel import (
    KernelData,
    Scratch,
    body_states,
    copy_into,
    evaluate_right_side,
    right_side,
)
from kneesim.model.state import kernel_state


def _trajectory(times, states):
    return (np.ascontiguousarray(times, dtype=float),
            np.ascontiguousarray(states, dtype=float))  # fmt: skip


def record_details(data: KernelData, scratch: Scratch, times: np.ndarray, states: np.ndarray):
    """Evaluate the model at each ``(times[k], states[k])`` and stack the detail arrays.

    Returns ``pose (n, nb, 3)``, ``velocity (n, nb, 3)``, ``fibre (n, nl, F)``,
    ``contact (n, nc, C)``, ``reaction (n, nb, 2)``, ``qdd (n, nq)``.
    """
    compiled, _state = right_side(data, scratch)
    return _record_details(compiled, scratch, *_trajectory(times, states))


def record_poses(data: KernelData, scratch: Scratch, times: np.ndarray,
                 states: np.ndarray) -> np.ndarray:
    """Centre-of-mass poses ``(n, nb, 3)`` along a trajectory: kinematics only, no forces
    (the same poses :func:`record_details` returns, at a fraction of its cost)."""
    return _record_poses(kernel_state(data, scratch), *_trajectory(times, states))


def record_quadriceps(data: KernelData, scratch: Scratch, times: np.ndarray,
                      states: np.ndarray) -> np.ndarray:
    """The quadriceps detail array (kernel ``QF_*`` columns) along a trajectory, ``(n, F)``."""
    compiled, _state = right_side(data, scratch)
    return _record_quadriceps(compiled, scratch, *_trajectory(times, states))


@numba.njit(cache=True)
def _record_details(rhs, scratch, times, states):
    n = len(times)
    pose = np.empty((n,) + scratch.pose.shape)
    velocity = np.empty((n,) + scratch.velocity.shape)
    fibre = np.empty((n,) + scratch.fibre.shape)
    contact = np.empty((n,) + scratch.contact.shape)
    reaction = np.empty((n,) + scratch.reaction.shape)
    qdd = np.empty((n,) + scratch.qdd.shape)
    for k in range(n):
        evaluate_right_side(rhs, times[k], states[k])
        copy_into(pose[k], scratch.pose)
        copy_into(velocity[k], scratch.velocity)
        copy_into(fibre[k], scratch.fibre)
        copy_into(contact[k], scratch.contact)
        copy_into(reaction[k], scratch.reaction)
        copy_into(qdd[k], scratch.qdd)
    return pose, velocity, fibre, contact, reaction, qdd


@numba.njit(cache=True)
def _record_poses(state, times, states):
    data, scratch = state.data, state.scratch
    n = len(times)
    nq = len(scratch.qdd)
    pose = np.empty((n,) + scratch.pose.shape)
    for k in range(n):
        body_states(data, times[k], states[k, :nq], states[k, nq:], scratch.pose,
                    scratch.rotation, scratch.velocity)  # fmt: skip
        copy_into(pose[k], scratch.pose)
    return pose


@numba.njit(cache=True)
def _record_quadriceps(rhs, scratch, times, states):
    n = len(times)
    quad = np.empty((n,) + scratch.quad.shape)
    for k in range(n):
        evaluate_right_side(rhs, times[k], states[k])
        copy_into(quad[k], scratch.quad)
    return quad
