#!/usr/bin/env bash
# The twenty-seventh session's call: the body count read on the device (RigidBodies.count_d), so a
# relabelling that adds or removes a body replays the graph instead of a step launched kernel by
# kernel and a capture. The graph tests on the card, then bench_paper.py --fast from .before
# (362d2d1, the code before) and this tree: the spike and the icicle after 45 steps, 30 timed steps
# each (median and mean).
source bench/gpu_pack.sh
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
NO_WARMUP=1 bash bench/gpu_session.sh pytest test/test_graph.py test/test_rigid_bodies.py >"$OUT/s27_tests.log" 2>&1
tail -3 "$OUT/s27_tests.log"
pack
STEPS="${STEPS:-30}" BENCH_TIMEOUT="${BENCH_TIMEOUT:-200}" before_after s27 45 "${SCENES:-ice_spike,icicle}"
