#!/usr/bin/env bash
# The twenty-fourth session's one measurement call (its device time mostly spent on starts that
# found no machine): bench_paper.py --fast after 45 steps of run-in (wet states), the heater and
# the icicle, from .before at cf3d079 and from this tree (the no-penetration change, the wider
# heat rows, the water's forces on boundaries as reactions of its own pairs), on one card.
source bench/gpu_pack.sh
NO_WARMUP=1 bash bench/gpu_session.sh pytest test/test_sph.py -k separate_pass >"$OUT/s24c_tests.log" 2>&1  # (unpacks Warp)
pack
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
for t in before after; do
  r=$PWD/.$t; [ "$t" = after ] && r=$PWD
  (cd "$r" && PYTHONPATH=/tmp/site:/tmp/site2:$r timeout "${BENCH_TIMEOUT:-130}" python3 bench/bench_paper.py --device cuda:0 \
     --fast --steps "${STEPS:-5}" --run-in "${RUN_IN:-45}" --no-example-sph \
     --scenes "${SCENES:-heater_behind_object,icicle}" \
     --json "$OUT/s24_wet_$t.json" 2>"$OUT/s24_wet_${t}_err.log" | grep -v "^|---" | tee "$OUT/s24_wet_$t.md")
  pack
done
