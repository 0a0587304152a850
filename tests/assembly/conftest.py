"""Fixtures of the assembly tests (morphology builders live in ``assembly_morphologies``)."""

import pytest

from murkit.params.preset import load_preset


@pytest.fixture(scope="session")
def preset():
    """The bluerov-tank preset."""
    return load_preset("bluerov-tank")
