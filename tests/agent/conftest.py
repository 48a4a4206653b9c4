"""The agent's end-to-end tests run a real `shocklab serve` with the service tests' fixtures."""

from __future__ import annotations

import pytest

from tests.service.conftest import (  # noqa: F401 (fixtures, found by name)
    _hermetic_environment,
    make_settings,
    postgres_admin,
)


@pytest.fixture(scope="module")
def backend() -> str:
    """The agent is a client: one database backend is enough for its tests."""
    return "sqlite"
