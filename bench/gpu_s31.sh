#!/usr/bin/env bash
# The thirty-first session's GPU calls (after a first call that copied .devwarp/a to /tmp/devwarp/a):
#   bash bench/gpu_s31.sh ab S:R,...  unpack (once a machine); for each scene S, bench_paper.py --fast with the
#                                     contact candidates queried every substep (keep_contact_lists=0) and kept
#                                     (contact.ContactLists, the default), one after the other in this call:
#                                     STEPS (10) timed steps after R (RUN_IN, 45)
#   bash bench/gpu_s31.sh tests       the contact, graph and heat-interval tests on the card
source bench/gpu_pack.sh
mode=${1:-ab}
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
unpack
if [ "$mode" = ab ]; then
  ab_scenes s31 keep_contact_lists 0,1 "$2"
else
  ICE_MELT_TEST_DEVICE=cuda:0 timeout 400 python3 -m pytest -q test/test_contact_interior.py test/test_graph.py \
    test/test_contact_stiffness.py -p no:cacheprovider >"$OUT/s31_tests.log" 2>&1
  tail -3 "$OUT/s31_tests.log"
  pack
fi
