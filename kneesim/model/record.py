"""Detail outputs (poses, fibre and contact quantities, pin reactions) along a trajectory."""

from __future__ import annotations

import numba
import numpy as np

from kneesim.model.kernel import body_states, copy_into, evaluate


@numba.njit(cache=True)
def record_details(data, scratch, times, states):
    """Evaluate the model at each ``(times[k], states[k])`` and stack the detail arrays.

    Returns ``pose (n, nb, 3)``, ``velocity (n, nb, 3)``, ``fibre (n, nl, F)``,
    ``contact (n, nc, C)``, ``reaction (n, nb, 2)``, ``qdd (n, nq)``.
    """
    n = len(times)
    pose = np.empty((n,) + scratch.pose.shape)
    velocity = np.empty((n,) + scratch.velocity.shape)
    fibre = np.empty((n,) + scratch.fibre.shape)
    contact = np.empty((n,) + scratch.contact.shape)
    reaction = np.empty((n,) + scratch.reaction.shape)
    qdd = np.empty((n,) + scratch.qdd.shape)
    for k in range(n):
        evaluate(data, scratch, times[k], states[k])
        copy_into(pose[k], scratch.pose)
        copy_into(velocity[k], scratch.velocity)
        copy_into(fibre[k], scratch.fibre)
        copy_into(contact[k], scratch.contact)
        copy_into(reaction[k], scratch.reaction)
        copy_into(qdd[k], scratch.qdd)
    return pose, velocity, fibre, contact, reaction, qdd


@numba.njit(cache=True)
def record_poses(data, scratch, times, states):
    """Centre-of-mass poses ``(n, nb, 3)`` along a trajectory: kinematics only, no forces
    (the same poses :func:`record_details` returns, at a fraction of its cost)."""
    n = len(times)
    nq = len(scratch.qdd)
    pose = np.empty((n,) + scratch.pose.shape)
    for k in range(n):
        body_states(data, times[k], states[k, :nq], states[k, nq:], scratch.pose,
                    scratch.rotation, scratch.velocity)  # fmt: skip
        copy_into(pose[k], scratch.pose)
    return pose


@numba.njit(cache=True)
def record_quadriceps(data, scratch, times, states):
    """The quadriceps detail array (kernel ``QF_*`` columns) along a trajectory, ``(n, F)``."""
    n = len(times)
    quad = np.empty((n,) + scratch.quad.shape)
    for k in range(n):
        evaluate(data, scratch, times[k], states[k])
        copy_into(quad[k], scratch.quad)
    return quad
