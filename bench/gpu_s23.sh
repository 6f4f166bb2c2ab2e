#!/usr/bin/env bash
# The twenty-third session's call (device tool, after the first call that copied .devwarp/a): the
# GPU tests of its changes (dfsph's convergence decision taken in the application pass, the solve
# state reset by the pass before a solve, p_implicit in advance_position, the heat pair build
# opened by stamp_moved: fewer launches a substep) and of the twenty-second session's (heat pair
# rows kept, the contact limit dropped where every body is pinned), then --fast from the tree in
# .before (d55f4d8, before both sessions) and from this one on the scenes they touch (example_sph
# beside the after run; 20 steps of run-in: the spike's drip reaches its steady 32 substeps by
# step 15). Outputs into $OUT, tarred into one file after each stage.
source bench/gpu_pack.sh
NO_WARMUP=1 PYTEST_TIMEOUT="${PYTEST_TIMEOUT:-200}" bash bench/gpu_session.sh pytest test/test_heat.py \
  test/test_adaptive_cfl.py test/test_water_neighbours.py test/test_dfsph.py \
  -k "${TESTS_K:-pair or kept or rows or pinned or another_limit or each_pass or still or hydrostatic or chebyshev or warm}"
pack
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
before_after s23 "${RUN_IN:-20}" ice_spike,heater_behind_object,statue_in_hot_water,icicle,large_melt
