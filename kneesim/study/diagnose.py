"""Diagnosis from a measured frequency response, and its validation on held-out knees.

Model (Bayesian model comparison over the simulated conditions). For condition ``c`` and a
knee with unit-cube parameters ``u``, the simulated relative amplitude at frequency ``f``
is ``m_c(u, f)``, replaced by the surrogate of :mod:`kneesim.analysis.sobol` fitted to the
sensitivity runs (its leave-one-out RMSE ``e_cf`` is added to the noise as model error).
A measurement ``y_f`` with standard deviation ``sigma_f`` (the CSV's ``sigma`` column, or
``noise x y_f``) has the likelihood, marginalised over the population of knees,

    p(y | c) = E_u[ prod_f N(y_f; m_c(u, f), sigma_f^2 + e_cf^2) ],

estimated over :data:`POPULATION_DRAWS` scrambled Sobol' points ``u`` (same distributions as
the study). With equal prior probability for each condition, the posterior is ``p(c | y) =
p(y | c) / sum_c' p(y | c')``. Conditions are grouped into classes by their deficient
ligament (``intact``, ``ACL``, ...); a class's posterior is the sum of its conditions'. The
strength of the winning class's ligament is the posterior mean over its simulated strengths,
with the smallest set of strengths holding :data:`CREDIBLE_MASS` of its posterior as the
interval (on the simulated strength grid). The data cannot tell the two most probable
classes apart when their Bayes factor is below :data:`DECISIVE_BAYES_FACTOR` (3: "not worth
more than a bare mention", Kass and Raftery 1995, J Am Stat Assoc 90:773, section 3.2).

The phase column of a measurement is read and checked but not used by this likelihood.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.special import logsumexp

from kneesim.analysis.sobol import Surrogate, fit_surrogate
from kneesim.config.inputs import check_regular_file
from kneesim.errors import KneesimUserError
from kneesim.output.sensitivity_results import SensitivityData, read_sensitivity
from kneesim.parameters.distributions import unit_samples

#: Population draws of the marginal likelihood (a power of two for the Sobol' points).
POPULATION_DRAWS = 4096
#: Seed of the population draws (fixed: the same measurement gives the same answer).
POPULATION_SEED = 12345
#: Bayes factor below which the two most probable classes are called indistinguishable.
DECISIVE_BAYES_FACTOR = 3.0
#: Posterior mass of the strength interval [-].
CREDIBLE_MASS = 0.9
#: Relative tolerance within which a measured frequency matches a simulated one [-].
FREQUENCY_RTOL = 1e-6
#: Default relative measurement noise when the CSV has no sigma column [-].
DEFAULT_NOISE = 0.02
REQUIRED_COLUMNS = ("frequency_hz", "relative_amplitude")
OPTIONAL_COLUMNS = ("phase_rad", "sigma")
#: Largest measurement file read [lines].
MAX_MEASUREMENT_LINES = 10_000


@dataclass(frozen=True)
class Measurement:
    frequency_hz: np.ndarray
    relative_amplitude: np.ndarray
    sigma: np.ndarray | None
    phase_rad: np.ndarray | None = None


def read_measurement(path: Path) -> Measurement:
    """Read ``frequency_hz, relative_amplitude[, phase_rad][, sigma]`` (CSV with a header)."""
    path = Path(path)
    check_regular_file(path, "measurement CSV")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise KneesimUserError(f"cannot read the measurement ({type(exc).__name__}); give a "
                               "UTF-8 CSV", source=str(path)) from None  # fmt: skip
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if len(lines) > MAX_MEASUREMENT_LINES:
        raise KneesimUserError(f"more than {MAX_MEASUREMENT_LINES} lines", source=str(path))
    rows = list(csv.reader(lines))
    if not rows:
        raise KneesimUserError("empty; write a header frequency_hz,relative_amplitude and one "
                               "row per frequency", source=str(path))  # fmt: skip
    header = [h.strip() for h in rows[0]]
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    unknown = [c for c in header if c not in REQUIRED_COLUMNS + OPTIONAL_COLUMNS]
    if missing or unknown:
        raise KneesimUserError(
            f"header {','.join(header)!r}: " + (f"missing {missing}" if missing else
                                                 f"unknown columns {unknown}")
            + "; use frequency_hz,relative_amplitude[,phase_rad][,sigma]", source=str(path))
    cols: dict[str, list[float]] = {h: [] for h in header}
    for n, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise KneesimUserError(f"line {n}: {len(row)} values, the header has {len(header)}",
                                   source=str(path))  # fmt: skip
        for h, v in zip(header, row, strict=True):
            try:
                x = float(v)
            except ValueError:
                x = math.nan
            if not math.isfinite(x):
                raise KneesimUserError(f"line {n}: {h} = {v.strip()!r} is not a finite number",
                                       source=str(path))  # fmt: skip
            cols[h].append(x)
    freq = np.array(cols["frequency_hz"])
    amp = np.array(cols["relative_amplitude"])
    if not len(freq):
        raise KneesimUserError("no data rows", source=str(path))
    if freq.min() <= 0 or amp.min() <= 0:
        raise KneesimUserError("frequency_hz and relative_amplitude must be positive",
                               source=str(path))  # fmt: skip
    if len(np.unique(freq)) != len(freq):
        raise KneesimUserError("a frequency appears twice; give one row per frequency",
                               source=str(path))  # fmt: skip
    sigma = np.array(cols["sigma"]) if "sigma" in cols else None
    if sigma is not None and sigma.min() <= 0:
        raise KneesimUserError("sigma must be positive (standard deviation of the relative "
                               "amplitude)", source=str(path))  # fmt: skip
    phase = np.array(cols["phase_rad"]) if "phase_rad" in cols else None
    return Measurement(freq, amp, sigma, phase)


def condition_class(deficient: list[str]) -> str:
    return "+".join(deficient) if deficient else "intact"


@dataclass
class DiagnosisModel:
    """Surrogates of every condition and frequency, and the population draws."""

    conditions: tuple[str, ...]
    classes: tuple[str, ...]  # per condition
    strength: np.ndarray  # per condition: the deficient ligament's strength (1 if intact)
    frequencies_hz: np.ndarray
    surrogates: list[list[Surrogate]]  # [condition][frequency]
    population: np.ndarray  # (draws, d)
    data: SensitivityData
    _pred: dict = field(default_factory=dict)

    @classmethod
    def from_data(cls, data: SensitivityData, fibre_ligaments: dict[str, str]) -> DiagnosisModel:
        samples = data.complete_samples()
        if len(samples) < 4:
            raise KneesimUserError(f"the sensitivity file has {len(samples)} complete samples; "
                                   "the diagnosis needs at least 4 (rerun kneesim sensitivity "
                                   "with more --samples, or --resume it)")  # fmt: skip
        classes, strength = [], []
        fibres = list(fibre_ligaments)
        for j in range(len(data.conditions)):
            s = data.strengths[j]
            weak = sorted({fibre_ligaments[fibres[i]] for i in np.flatnonzero(s < 1)})
            classes.append(condition_class(weak))
            strength.append(float(s[s < 1].mean()) if weak else 1.0)
        u = data.unit_sample[samples]
        surrogates = [[fit_surrogate(u, data.relative_amplitude[samples, j, k])
                       for k in range(len(data.frequencies_hz))]
                      for j in range(len(data.conditions))]  # fmt: skip
        population = unit_samples(POPULATION_DRAWS, u.shape[1], "sobol", POPULATION_SEED)
        return cls(data.conditions, tuple(classes), np.array(strength), data.frequencies_hz,
                   surrogates, population, data)  # fmt: skip

    def frequency_indices(self, frequency_hz: np.ndarray, source: str = "measurement") -> list:
        out = []
        for f in frequency_hz:
            match = np.flatnonzero(np.isclose(self.frequencies_hz, f, rtol=FREQUENCY_RTOL))
            if not len(match):
                have = ", ".join(f"{x:g}" for x in self.frequencies_hz)
                raise KneesimUserError(f"{f:g} Hz was not simulated; measure at (a subset of) "
                                       f"{have} Hz or rerun kneesim sensitivity with those "
                                       "frequencies", source=source)  # fmt: skip
            out.append(int(match[0]))
        return out

    def predictions(self, j: int, k: int) -> np.ndarray:
        """Surrogate amplitudes of condition ``j`` at frequency ``k`` over the population."""
        if (j, k) not in self._pred:
            self._pred[(j, k)] = self.surrogates[j][k].predict(self.population)
        return self._pred[(j, k)]


@dataclass
class Diagnosis:
    """Ranked conditions, the strength estimate and whether the data decide."""

    log_evidence: np.ndarray  # per condition
    posterior: np.ndarray  # per condition
    classes: tuple[str, ...]  # distinct, ranked by posterior
    class_posterior: np.ndarray
    best_class: str
    strength: float | None  # posterior mean strength of the best class (None for intact)
    strength_interval: tuple[float, float] | None
    bayes_factor: float  # best class over the runner-up
    decisive: bool

    def statement(self) -> str:
        if self.decisive:
            return (f"most probable: {self.best_class} (posterior {self.class_posterior[0]:.2f}, "
                    f"Bayes factor {self.bayes_factor:.3g} over {self.classes[1]})"
                    if len(self.classes) > 1 else f"most probable: {self.best_class}")
        return (f"the data cannot tell {self.classes[0]} and {self.classes[1]} apart (Bayes "
                f"factor {self.bayes_factor:.2f} < {DECISIVE_BAYES_FACTOR:g})")


def diagnose(model: DiagnosisModel, frequency_hz, relative_amplitude, sigma=None,
             noise: float = DEFAULT_NOISE, source: str = "measurement") -> Diagnosis:
    """Posterior over the conditions for one measured response (module docstring)."""
    y = np.asarray(relative_amplitude, dtype=float)
    ks = model.frequency_indices(np.asarray(frequency_hz, dtype=float), source)
    sd = np.asarray(sigma, dtype=float) if sigma is not None else noise * y
    n_c = len(model.conditions)
    log_ev = np.empty(n_c)
    for j in range(n_c):
        ll = np.zeros(len(model.population))
        for i, k in enumerate(ks):
            var = sd[i] ** 2 + model.surrogates[j][k].loo_rmse ** 2
            r = y[i] - model.predictions(j, k)
            ll += -0.5 * (r * r / var + math.log(2 * math.pi * var))
        log_ev[j] = logsumexp(ll) - math.log(len(ll))
    post = np.exp(log_ev - logsumexp(log_ev))
    names = sorted(set(model.classes), key=model.classes.index)
    cls_post = np.array([post[[c == n for c in model.classes]].sum() for n in names])
    order = np.argsort(-cls_post, kind="stable")
    names = [names[i] for i in order]
    cls_post = cls_post[order]
    best = names[0]
    if len(names) > 1:
        ev = {n: logsumexp(log_ev[[c == n for c in model.classes]])
              - math.log(sum(c == n for c in model.classes)) for n in names}  # fmt: skip
        bf = float(np.exp(min(ev[names[0]] - ev[names[1]], 700.0)))
    else:
        bf = float("inf")
    strength = interval = None
    if best != "intact":
        members = [j for j, c in enumerate(model.classes) if c == best]
        w = post[members] / post[members].sum()
        s = model.strength[members]
        strength = float(np.sum(w * s))
        order_s = np.argsort(-w, kind="stable")
        kept, mass = [], 0.0
        for i in order_s:
            kept.append(s[i])
            mass += w[i]
            if mass >= CREDIBLE_MASS:
                break
        interval = (float(min(kept)), float(max(kept)))
    return Diagnosis(log_ev, post, tuple(names), cls_post, best, strength, interval, bf,
                     bf >= DECISIVE_BAYES_FACTOR)  # fmt: skip


def load_model(path: Path) -> DiagnosisModel:
    from kneesim.model.knee import LIGAMENT_FIBRES

    fibre_ligaments = {f: lig for lig, fibres in LIGAMENT_FIBRES.items() for f in fibres}
    from kneesim.anatomy import FIBRE_NAMES

    return DiagnosisModel.from_data(read_sensitivity(path),
                                    {f: fibre_ligaments[f] for f in FIBRE_NAMES})


def validate(model: DiagnosisModel, held_out: SensitivityData, noise_levels: list[float],
             seed: int = 0) -> dict:
    """Diagnose every held-out (knee, condition) blind with each noise level.

    Gaussian noise of standard deviation ``noise x amplitude`` is added to each simulated
    amplitude (one draw per case, ``numpy`` generator seeded with ``seed``); the diagnosis is
    told that noise level. Returns the class confusion matrices (noise, true, predicted),
    accuracy, mean absolute strength error of right deficient diagnoses, and the fraction
    called indistinguishable.
    """
    classes = sorted(set(model.classes), key=model.classes.index)
    if tuple(held_out.conditions) != tuple(model.conditions):
        raise KneesimUserError("the held-out file has other conditions than the training file;"
                               " run both from the same scenario")  # fmt: skip
    rng = np.random.default_rng(seed)
    samples = held_out.complete_samples()
    conf = np.zeros((len(noise_levels), len(classes), len(classes)), dtype=np.int64)
    acc, s_err, ambiguous = [], [], []
    for a, noise in enumerate(noise_levels):
        errors, n_amb = [], 0
        for s in samples:
            for j in range(len(held_out.conditions)):
                clean = held_out.relative_amplitude[s, j]
                y = clean * (1 + noise * rng.standard_normal(len(clean)))
                y = np.maximum(y, 1e-6)
                d = diagnose(model, held_out.frequencies_hz, y, noise=noise)
                truth = model.classes[j]
                conf[a, classes.index(truth), classes.index(d.best_class)] += 1
                n_amb += not d.decisive
                if truth == d.best_class and truth != "intact":
                    errors.append(abs(d.strength - model.strength[j]))
        total = conf[a].sum()
        acc.append(np.trace(conf[a]) / total if total else np.nan)
        s_err.append(float(np.mean(errors)) if errors else np.nan)
        ambiguous.append(n_amb / total if total else np.nan)
    return {"classes": classes, "confusion": conf, "accuracy": np.array(acc),
            "strength_error": np.array(s_err), "ambiguous": np.array(ambiguous),
            "n_cases": len(samples) * len(held_out.conditions)}  # fmt: skip
