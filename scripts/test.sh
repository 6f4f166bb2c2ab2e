#!/usr/bin/env bash
# Runs the whole test suite (on Warp's CPU backend), setting the machine up first if needed.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
# Warp's CPU backend runs a kernel on one thread, so the tests run in ICE_MELT_TEST_WORKERS worker
# processes (pytest-xdist, default 2: CI's and these machines' cores; 0 runs them in this process).
# loadscope: a module's tests run on one worker, in file order, so a module-scoped fixture (a node
# process, a built scene) is made once, as in a serial run; modules go to whichever worker is free.
# Each worker's ROS tests use a DDS domain of their own (test/conftest.py).
# --max-worker-restart=0: a worker that dies (a segfault in a native library) ends the run at once,
# naming its test; pytest-xdist 3.8's loadscope otherwise replaces the worker and can then wait
# forever for work it never hands out (pytest-xdist #1323; CI hung this way on 2026-12-21).
# Arguments go to pytest: with no test path among them it runs test/ (pytest.ini's testpaths),
# with one (test/test_heat.py, test/test_heat.py::test_x) only that.
exec .venv/bin/python -m pytest -q -p no:cacheprovider -n "${ICE_MELT_TEST_WORKERS:-2}" --dist loadscope --max-worker-restart=0 "$@"
