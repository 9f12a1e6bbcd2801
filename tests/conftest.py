"""Shared fixtures: the default knee and the Table 5 knee, each built once per session."""

import pytest

from kneesim.model.knee import build_knee_model
from kneesim.parameters import load_parameter_set, parameter_set_path


@pytest.fixture(scope="session")
def knee():
    """The default parameter set (lenhart2015)."""
    params, profiles, _ = load_parameter_set()
    return build_knee_model(params, profiles)


@pytest.fixture(scope="session")
def table5_knee():
    """The granados2015_table5 set: tests of results stored for it, and of its findings."""
    params, profiles, _ = load_parameter_set(parameter_set_path("granados2015_table5"))
    return build_knee_model(params, profiles)
