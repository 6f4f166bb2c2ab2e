#!/usr/bin/env bash
# For the next session's GPU call (the twenty-seventh session's device time ran out before it):
# the substep graphs (Simulation graph="substep", the default) against one graph a step. The graph
# tests on the card; bench_ab.py graph_granularity (the replays) on the spike and the icicle; then
# bench_paper.py --fast with each (the means: captures included), 30 timed steps after 45.
source bench/gpu_pack.sh
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
# (the twenty-eighth session: the water held off the walls' voxel faces and the boundary step
# bounded everywhere, test_sph.py and the floating block, which failed on the H200 before)
NO_WARMUP=1 bash bench/gpu_session.sh pytest test/test_graph.py test/test_heat.py test/test_contact_interior.py \
  test/test_sph.py "test/test_rigid_bodies.py::test_ice_block_floats_upright_near_the_density_ratio" \
  >"$OUT/s28_tests.log" 2>&1
tail -3 "$OUT/s28_tests.log"
pack
RUN_IN=45 BENCH_TIMEOUT="${BENCH_TIMEOUT:-250}" ab s28 graph_granularity "${SCENES:-ice_spike,icicle}"
for g in substep step; do
  timeout 200 python3 bench/bench_paper.py --device cuda:0 --fast --graph "$g" --steps 30 --run-in 45 --no-example-sph \
    --scenes "${SCENES:-ice_spike,icicle}" --json "$OUT/s28_paper_$g.json" 2>"$OUT/s28_paper_${g}_err.log" \
    | grep -v "^|---" | tee "$OUT/s28_paper_$g.md"
  pack
done
# heat's builds without stamps while everything moves (heat.MOSTLY_MOVED) against stamping always
RUN_IN=45 BENCH_TIMEOUT=200 ab s28 heat_rows large_melt
