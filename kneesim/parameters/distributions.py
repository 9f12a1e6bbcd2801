"""Uncertain parameters as data: distributions of a parameter set's values, and sampling.

An uncertainty file (``kneesim/parameters/data/<set>_uncertainty.yaml``) names, for one
parameter set, the values that vary between people and how: each uncertain parameter has
the dotted keys of the parameter set it acts on, how it acts (``scale``: value = nominal x
factor; ``offset``: value = nominal + delta; ``value``: value = the draw), a distribution
with its unit and a source. The nominal values stay in the parameter set, so a
recalibrated set keeps its spreads.

Distributions (``kind``):

* ``normal``: ``mean``, ``sd``;
* ``uniform``: ``lower``, ``upper``;
* ``lognormal``: ``median``, ``sigma_log`` (standard deviation of the natural logarithm);
* ``normal`` and ``lognormal`` may be truncated to ``truncate: [lower, upper]`` (the
  distribution conditioned on that interval).

Samples are drawn on the unit hypercube (scrambled Sobol' points, or a Latin hypercube,
``scipy.stats.qmc``) and mapped through each parameter's inverse distribution function, so
the same unit sample gives the same knee on every platform.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator
from scipy import stats
from scipy.stats import qmc

from kneesim.config.yaml_io import load_yaml_mapping, validation_error_to_user_error
from kneesim.errors import KneesimUserError
from kneesim.parameters import data_path

#: Uncertainty file shipped for each named parameter set.
UNCERTAINTY_FILES = {"lenhart2015": "lenhart2015_uncertainty.yaml"}
SAMPLING_METHODS = ("sobol", "lhs")
#: Unit-cube draws are kept this far inside (0, 1) so that an untruncated distribution's
#: inverse stays finite [-] (a normal at 1e-12 is 7.0 standard deviations out).
UNIT_EPS = 1e-12


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class _Truncatable(_Strict, ABC):
    truncate: tuple[float, float] | None = Field(
        None, description="[lower, upper]: the distribution conditioned on this interval")

    @model_validator(mode="after")
    def _interval(self):
        if self.truncate is not None:
            lo, hi = self.truncate
            if not lo < hi:
                raise ValueError(f"truncate must be an increasing interval [lower, upper], got "
                                 f"[{lo:g}, {hi:g}]")
            if self._frozen().cdf(hi) - self._frozen().cdf(lo) <= 0:
                raise ValueError("the truncation interval holds no probability; widen it")
        return self

    @abstractmethod
    def _frozen(self):
        """The scipy.stats distribution before truncation (each distribution defines it)."""

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """Inverse distribution function at unit draws ``u`` (truncation applied)."""
        dist = self._frozen()
        u = np.clip(np.asarray(u, dtype=float), UNIT_EPS, 1 - UNIT_EPS)
        if self.truncate is None:
            return dist.ppf(u)
        lo, hi = dist.cdf(self.truncate[0]), dist.cdf(self.truncate[1])
        return np.clip(dist.ppf(lo + u * (hi - lo)), *self.truncate)

    def support(self) -> tuple[float, float]:
        if self.truncate is not None:
            return self.truncate
        return tuple(float(v) for v in self._frozen().support())


class NormalSpec(_Truncatable):
    kind: Literal["normal"]
    mean: float
    sd: float = Field(gt=0, description="standard deviation, in the parameter's unit")

    def _frozen(self):
        return stats.norm(self.mean, self.sd)


class LogNormalSpec(_Truncatable):
    kind: Literal["lognormal"]
    median: float = Field(gt=0)
    sigma_log: float = Field(gt=0, le=5, description="standard deviation of ln(value) [-]")

    def _frozen(self):
        return stats.lognorm(s=self.sigma_log, scale=self.median)


class UniformSpec(_Strict):
    kind: Literal["uniform"]
    lower: float
    upper: float

    @model_validator(mode="after")
    def _order(self) -> UniformSpec:
        if not self.lower < self.upper:
            raise ValueError(f"lower ({self.lower:g}) must be below upper ({self.upper:g})")
        return self

    def ppf(self, u: np.ndarray) -> np.ndarray:
        return self.lower + np.asarray(u, dtype=float) * (self.upper - self.lower)

    def support(self) -> tuple[float, float]:
        return self.lower, self.upper


Distribution = Annotated[NormalSpec | LogNormalSpec | UniformSpec, Field(discriminator="kind")]


class UncertainParameter(_Strict):
    """One uncertain quantity and the parameter-set values it moves."""

    keys: list[str] = Field(min_length=1, description="dotted keys of the parameter set")
    apply: Literal["scale", "offset", "value"] = Field(
        description="scale: nominal x draw; offset: nominal + draw; value: the draw")
    units: str = Field(description="unit of the draw ('1' for a factor or a strain)")
    distribution: Distribution
    source: str = Field(min_length=1, description="paper, table, or ESTIMATE with its reason")

    @model_validator(mode="after")
    def _positive_factor(self) -> UncertainParameter:
        if self.apply == "scale" and self.distribution.support()[0] < 0:
            raise ValueError("a scale factor must be positive: use a lognormal, a uniform with "
                             "lower >= 0 or truncate the normal above 0")
        return self


class UncertaintySpec(_Strict):
    """The uncertainty file of a parameter set."""

    parameter_set: str
    description: str = ""
    parameters: dict[str, UncertainParameter] = Field(min_length=1)


def _nominal(raw: dict[str, Any], dotted: str) -> float:
    node: Any = raw
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            raise KeyError(dotted)
        node = node[part]
    if isinstance(node, bool) or not isinstance(node, int | float | str):
        raise TypeError(dotted)
    try:  # YAML 1.1 reads 0.6e8 (no sign in the exponent) as text; the schema coerces it
        return float(node)
    except ValueError:
        raise TypeError(dotted) from None


class Uncertainty:
    """A validated uncertainty file bound to the raw parameter set it acts on."""

    def __init__(self, spec: UncertaintySpec, parameter_raw: dict[str, Any], source: str):
        self.spec, self.source = spec, source
        self.names = tuple(spec.parameters)
        self.nominal: dict[str, float] = {}
        for name, p in spec.parameters.items():
            for key in p.keys:
                try:
                    self.nominal[key] = _nominal(parameter_raw, key)
                except KeyError:
                    raise KneesimUserError(f"no such parameter {key!r} in the parameter set; "
                                           "check the dotted key", source=source,
                                           key=f"parameters.{name}.keys") from None
                except TypeError:
                    raise KneesimUserError(f"{key!r} is not a number in the parameter set",
                                           source=source,
                                           key=f"parameters.{name}.keys") from None

    def subset(self, names: list[str] | None) -> Uncertainty:
        """The same file restricted to ``names`` (all if None); unknown names are an error."""
        if not names:
            return self
        unknown = [n for n in names if n not in self.spec.parameters]
        if unknown:
            raise KneesimUserError(f"unknown uncertain parameters {unknown}; use some of "
                                   + ", ".join(self.names), key="sensitivity.parameters")
        kept = {n: self.spec.parameters[n] for n in names}
        out = Uncertainty.__new__(Uncertainty)
        out.spec = self.spec.model_copy(update={"parameters": kept})
        out.source, out.names = self.source, tuple(kept)
        out.nominal = {k: v for k, v in self.nominal.items()
                       if any(k in p.keys for p in kept.values())}  # fmt: skip
        return out

    @property
    def units(self) -> tuple[str, ...]:
        return tuple(self.spec.parameters[n].units for n in self.names)

    def values(self, unit: np.ndarray) -> np.ndarray:
        """Draws (n, d) in each parameter's unit from unit-cube points ``unit`` (n, d)."""
        unit = np.atleast_2d(np.asarray(unit, dtype=float))
        if unit.shape[1] != len(self.names):
            raise ValueError(f"unit samples have {unit.shape[1]} columns, not {len(self.names)}")
        return np.column_stack([self.spec.parameters[n].distribution.ppf(unit[:, j])
                                for j, n in enumerate(self.names)])  # fmt: skip

    def overrides(self, draw: np.ndarray) -> dict[str, float]:
        """Dotted-key overrides of the parameter set for one draw (d,)."""
        out: dict[str, float] = {}
        for value, name in zip(np.asarray(draw, dtype=float), self.names, strict=True):
            p = self.spec.parameters[name]
            for key in p.keys:
                nominal = self.nominal[key]
                new = {"scale": nominal * value, "offset": nominal + value,
                       "value": value}[p.apply]  # fmt: skip
                out[key] = float(new)
        return out


def uncertainty_path(parameter_set: str, source: str | None = None) -> Path:
    """The shipped uncertainty file of a named parameter set; a user error if none."""
    if parameter_set not in UNCERTAINTY_FILES:
        raise KneesimUserError(f"no uncertainty file is shipped for the parameter set "
                               f"{parameter_set!r} (only {', '.join(UNCERTAINTY_FILES)}); give "
                               "one with sensitivity.uncertainty", source=source,
                               key="sensitivity.uncertainty")  # fmt: skip
    return data_path(UNCERTAINTY_FILES[parameter_set])


def load_uncertainty(path: Path, parameter_raw: dict[str, Any]) -> Uncertainty:
    """Read and validate an uncertainty file against the raw parameter set it acts on."""
    raw = load_yaml_mapping(Path(path), "uncertainty file")
    try:
        spec = UncertaintySpec.model_validate(raw)
    except ValidationError as exc:
        raise validation_error_to_user_error(exc, str(path)) from None
    if spec.parameter_set != parameter_raw.get("name"):
        raise KneesimUserError(f"the file is for the parameter set {spec.parameter_set!r}, not "
                               f"{parameter_raw.get('name')!r}; use the matching file",
                               source=str(path), key="parameter_set")  # fmt: skip
    return Uncertainty(spec, parameter_raw, str(path))


def unit_samples(n: int, d: int, method: str = "sobol", seed: int = 0) -> np.ndarray:
    """``n`` points of the unit hypercube ``[0, 1)^d`` (n, d).

    ``sobol``: the first ``n`` of ``2^ceil(log2 n)`` scrambled Sobol' points (Owen
    scrambling, ``scipy.stats.qmc.Sobol``); every prefix of a power-of-two length keeps the
    sequence's balance, and a larger ``n`` with the same seed extends a smaller one.
    ``lhs``: a Latin hypercube of ``n`` points (``scipy.stats.qmc.LatinHypercube``).
    """
    if n < 1 or d < 1:
        raise ValueError("n and d must be positive")
    if method == "sobol":
        m = max(math.ceil(math.log2(n)), 0)
        return qmc.Sobol(d, scramble=True, seed=seed).random_base2(m)[:n]
    if method == "lhs":
        return qmc.LatinHypercube(d, seed=seed).random(n)
    raise ValueError(f"unknown sampling method {method!r}; use one of {SAMPLING_METHODS}")
