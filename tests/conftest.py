"""Test-session set-up: the test run is an entry point, so it applies the CPU XLA flag that
`python -m quadnav_jax.train` applies, before any test starts JAX's backend; and record_property
takes the numpy scalars the tests record."""

import numpy as np
import pytest

from quadnav_jax.runtime import configure_xla

configure_xla()


@pytest.fixture
def record_property(record_property):
    """pytest's record_property, taking numpy scalars as their Python numbers: the suite's xdist
    workers send recorded values to the main process over execnet, which cannot send numpy types
    (a worker that tries stops with an internal error instead of a test failure)."""

    def record(name: str, value) -> None:
        record_property(name, value.item() if isinstance(value, np.generic) else value)

    return record
