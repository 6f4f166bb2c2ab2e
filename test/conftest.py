"""Shared test set-up: Warp on the CPU, quiet, kernel cache reused between runs."""

import os

import pytest


# The suite runs on Warp's CPU backend (CI has no GPU); ICE_MELT_TEST_DEVICE=cuda:0 runs the same
# tests on a GPU (done through the device tool, see bench/RESULTS.md).
DEVICE = os.environ.get("ICE_MELT_TEST_DEVICE", "cpu")


def pytest_configure(config):
    import warp as wp

    wp.config.log_level = 40
    wp.init()


@pytest.fixture(scope="session")
def device():
    return DEVICE
