"""Shared test set-up: Warp on the CPU, quiet, kernel cache reused between runs."""

import os

import pytest

os.environ.setdefault("RERUN", "off")


def pytest_configure(config):
    import warp as wp

    wp.config.log_level = 40
    wp.init()


@pytest.fixture(scope="session")
def device():
    return "cpu"
