#!/usr/bin/env bash
# The twenty-second session's call (device tool, after the first call that copied .devwarp/a): the
# GPU tests of its changes (heat pair rows kept where nothing moved; the contact limit dropped
# where every body is pinned) and of the twenty-first session's passes not yet run on a GPU (the
# per-pass table test, radiation's and the statistics' block sums, union-find's retry), then
# --fast from the tree in .before and from this one on the scenes the changes touch (example_sph
# beside the after run; 20 steps of run-in: the spike's drip reaches its steady 32 substeps by
# step 15). Outputs into $OUT, tarred into one file after each stage.
source bench/gpu_pack.sh
NO_WARMUP=1 PYTEST_TIMEOUT="${PYTEST_TIMEOUT:-200}" bash bench/gpu_session.sh pytest test/test_heat.py \
  test/test_adaptive_cfl.py test/test_water_neighbours.py test/test_radiation.py test/test_rigid_bodies.py \
  -k "${TESTS_K:-pair or kept or rows or pinned or another_limit or each_pass or union_find or labels or books or energy}"
pack
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
before_after s22 "${RUN_IN:-20}" heater_behind_object,ice_spike,icicle,large_melt
