"""Shared fixtures of racoon_dynamics' unit tests: the models load once per session."""

from __future__ import annotations

import pytest

from racoon_dynamics.models import ServicerModel, TargetModel, load_servicer, load_target


@pytest.fixture(scope="session")
def servicer() -> ServicerModel:
    return load_servicer()


@pytest.fixture(scope="session")
def target() -> TargetModel:
    return load_target()
