#!/usr/bin/env bash
# The twenty-seventh session's second call: count_contacts over a list of the particles that count,
# by the lanes of a block where there are at most 4 a block (contact.ContactLists.lane_rows). The
# contact tests on the card (lanes' rows against threads' rows; the skips' runs), the floating-block
# test at 362d2d1 (.before) as a check that its GPU failure predates this session, then bench_ab.py's
# contact_search on the spike and large_melt (45 steps of run-in).
source bench/gpu_pack.sh
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
NO_WARMUP=1 bash bench/gpu_session.sh pytest test/test_contact_interior.py test/test_graph.py >"$OUT/s27b_tests.log" 2>&1
tail -3 "$OUT/s27b_tests.log"
pack
(cd .before && PYTHONPATH=/tmp/site:/tmp/site2:$PWD ICE_MELT_TEST_DEVICE=cuda:0 timeout 120 python3 -m pytest -q -p no:cacheprovider \
  test/test_rigid_bodies.py -k floats_upright_near >"$OUT/s27b_before_float.log" 2>&1; tail -2 "$OUT/s27b_before_float.log")
pack
RUN_IN=45 BENCH_TIMEOUT="${BENCH_TIMEOUT:-300}" ab s27b contact_search "${SCENES:-ice_spike,large_melt}"
