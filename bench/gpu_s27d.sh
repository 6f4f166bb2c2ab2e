#!/usr/bin/env bash
# The twenty-seventh session's check after its review mend (neighbour_lanes.lane_run: the lanes'
# runs of cells written once for heat's rows and the contacts' rows): the lanes' tests on the card.
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
NO_WARMUP=1 bash bench/gpu_session.sh pytest test/test_heat.py test/test_contact_interior.py -k "pair or lanes" \
  >"$OUT/s27d_tests.log" 2>&1
tail -3 "$OUT/s27d_tests.log"
