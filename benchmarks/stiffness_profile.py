"""Where the steps of the viscoelastic nervous leg go: stiffness and kinks (docs/speed.md).

    .venv/bin/python benchmarks/stiffness_profile.py

On the side-by-side case (1 s at 40 Hz, intact default knee, ``side_by_side.build_case``):

* the eigenvalues of the forward-difference Jacobian (the integrators' own ``_jacobian``) at
  100 points of a dopri5 trajectory, for the model as is and with the contact, the fibres or
  the strain-rate factor removed (the largest magnitude tells which term sets the stiffness);
  with dopri5's mean step, ``h |lambda|`` against its stability interval (~3.3);
* the crossings of the clipped strain-rate range (``rate_min``, ``rate_max``) and of the
  slack length by the fibres after the ramp, and the accepted / rejected steps of dopri5 for
  the model as is, without the clip (a numerical experiment) and with elastic fibres.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from kneesim.model.integrate import SolverOptions, _jacobian, integrate
from kneesim.model.kernel import FIB_STRAIN, FIB_STRAIN_RATE, rhs
from kneesim.model.record import record_details

sys.path.insert(0, str(Path(__file__).resolve().parent))
from side_by_side import build_case  # noqa: E402

EIGEN_POINTS = 100
SAMPLES = 40_000  # output samples over the second, for counting crossings
RAMP_END_S = 0.05  # the excitation ramp (2 periods at 40 Hz)
DOPRI5_STABILITY_INTERVAL = 3.3  # |h lambda| on the negative real axis (Hairer et al. IV.2)
UNBOUNDED_RATE_PER_S = 1e9  # a clip range that never binds [1/s]


def jacobian(data, scratch, t, y):
    n = len(y)
    f0 = rhs(data, scratch, t, y)
    jac, dfdt = np.empty((n, n)), np.empty(n)
    _jacobian(data, scratch, t, y, f0, scratch.contact_wrench.copy(), jac, dfdt, np.empty(n),
              np.empty(n))  # fmt: skip
    return jac


def variants(data):
    """The model as is and with one group of terms removed."""
    no_factor = data.fibre_visco.copy()
    no_factor[:, 0] = 0.0
    unclipped = data.fibre_visco.copy()
    unclipped[:, 5], unclipped[:, 6] = -UNBOUNDED_RATE_PER_S, UNBOUNDED_RATE_PER_S
    return {
        "as is": data,
        "no contact": data._replace(contact_law=data.contact_law * 0.0),
        "no fibres": data._replace(fibre_strength=data.fibre_strength * 0.0),
        "elastic fibres": data._replace(fibre_visco=no_factor),
        "strain-rate factor not clipped": data._replace(fibre_visco=unclipped),
    }


def main() -> None:
    model, _, y0, _ = build_case()
    t_eval = np.linspace(0.0, 1.0, SAMPLES + 1)[1:]
    cases = variants(model.data)
    trajectory = integrate(model.data, model.scratch(), 0.0, y0, t_eval, SolverOptions())
    mean_step = 1.0 / trajectory.n_accepted
    print(f"dopri5 mean step {mean_step * 1e6:.0f} us")
    picks = np.linspace(0, SAMPLES - 1, EIGEN_POINTS).astype(int)
    print("largest |eigenvalue| of df/dy [1/s] over the trajectory: median, max; h|lambda|")
    for name in ("as is", "no contact", "no fibres", "elastic fibres"):
        largest = np.array([np.abs(np.linalg.eigvals(
            jacobian(cases[name], model.scratch(), t_eval[k], trajectory.samples[k]))).max()
            for k in picks])  # fmt: skip
        print(f"  {name:<16} {np.median(largest):9.0f} {largest.max():9.0f}   "
              f"{np.median(largest) * mean_step:.2f}-{largest.max() * mean_step:.2f} "
              f"(stability interval {DOPRI5_STABILITY_INTERVAL})")
    print("dopri5 at rtol 1e-6: steps, and fibre crossings after the ramp")
    after = t_eval > RAMP_END_S
    for name in ("as is", "strain-rate factor not clipped", "elastic fibres"):
        data = cases[name]
        seg = integrate(data, model.scratch(), 0.0, y0, t_eval, SolverOptions())
        fibres = record_details(data, model.scratch(), t_eval, seg.samples)[2][after]
        rate, strain = fibres[:, :, FIB_STRAIN_RATE], fibres[:, :, FIB_STRAIN]
        lo, hi = data.fibre_visco[:, 5], data.fibre_visco[:, 6]
        count = lambda x: int((np.diff(np.sign(x), axis=0) != 0).sum())  # noqa: E731
        print(f"  {name:<31} accepted {seg.n_accepted:5d} rejected {seg.n_rejected:5d} "
              f"RHS {seg.n_rhs:6d}; crossings of rate_min {count(rate - lo):4d}, "
              f"rate_max {count(rate - hi):4d}, slack {count(strain):4d}")  # fmt: skip


if __name__ == "__main__":
    main()
