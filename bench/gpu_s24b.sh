#!/usr/bin/env bash
# The twenty-fourth session's third call: bench_paper.py --fast after 45 steps of run-in (wet
# states) on the four scenes that start dry, from three trees one after the other on one card:
# .before at cf3d079 (before the no-penetration change), .mid at c1cb52a (the no-penetration change
# and the wider heat rows) and this one (the water's forces on boundaries as the reactions of its
# own pairs: no boundary list walked).
source bench/gpu_pack.sh
NO_WARMUP=1 bash bench/gpu_session.sh pytest test/test_sph.py -k separate_pass >"$OUT/s24b_tests.log" 2>&1  # (unpacks Warp)
pack
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
for t in before mid after; do
  r=$PWD/.$t; [ "$t" = after ] && r=$PWD
  (cd "$r" && PYTHONPATH=/tmp/site:/tmp/site2:$r timeout "${BENCH_TIMEOUT:-150}" python3 bench/bench_paper.py --device cuda:0 \
     --fast --steps "${STEPS:-6}" --run-in "${RUN_IN:-45}" --no-example-sph \
     --scenes "${SCENES:-heater_behind_object,icicle,ice_spike,large_melt}" \
     --json "$OUT/s24_wet_$t.json" 2>"$OUT/s24_wet_${t}_err.log" | grep -v "^|---" | tee "$OUT/s24_wet_$t.md")
  pack
done
