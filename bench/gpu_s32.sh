#!/usr/bin/env bash
# The thirty-second and thirty-third sessions' GPU calls (after a first call that copied .devwarp/a to /tmp/devwarp/a):
#   bash bench/gpu_s32.sh ab TAG OPTION VALUES S:R,...   unpack (once a machine), then gpu_pack.sh's ab_scenes:
#        each scene with OPTION (a Solver switch, or set:KEY for a scene setting) at each value in turn
#   bash bench/gpu_s32.sh tests FILE...                  those test files on the card
#   bash bench/gpu_s32.sh icicle                         the icicle as it was (its domain's floor 10 cm below
#        the tip, closed; every voxel of its roof) and as it ships now (a floor 2.6 cm below the tip,
#        open: drains.py; the roof hollowed), one after the other: STEPS (10) after RUN_IN (45)
#   bash bench/gpu_s32.sh table S:R,...                 bench_paper.py --fast on each scene (no example_sph):
#        STEPS (10) after R, into $OUT/s32_TAG_S.{json,md} (TAG: table)
#   bash bench/gpu_s32.sh trees TAG RUN_IN SCENES TREE...  gpu_pack.sh's trees: each scene from each tree in turn
#        (before: the tree in .before, carried; after: this one)
source bench/gpu_pack.sh
mode=${1:-ab}
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
unpack
if [ "$mode" = ab ]; then
  ab_scenes "$2" "$3" "$4" "$5"
elif [ "$mode" = icicle ]; then
  old=(--set "domain.min_m=[-0.13025,-0.13025,0.00825]" --set "domain.max_m=[0.13025,0.13025,0.30625]"
       --set "domain.open_faces=[]" --set "solver.hollow_rigid_objects=false")
  for v in before after; do
    x=(); [ "$v" = before ] && x=("${old[@]}")
    timeout "${BENCH_TIMEOUT:-300}" python3 bench/bench_paper.py --device cuda:0 --fast --steps "${STEPS:-10}" \
      --run-in "${RUN_IN:-45}" --no-example-sph --scenes icicle "${x[@]}" --json "$OUT/s32_icicle_$v.json" \
      2>"$OUT/s32_icicle_${v}_err.log" | grep -v "^|---" | tee "$OUT/s32_icicle_$v.md"
    pack
  done
elif [ "$mode" = trees ]; then
  SCENES=$4 trees "$2" "$3" "$4" "${@:5}"
elif [ "$mode" = table ]; then
  for item in ${2//,/ }; do
    s=${item%%:*}; r=${item#*:}
    timeout "${BENCH_TIMEOUT:-200}" python3 bench/bench_paper.py --device cuda:0 --fast --steps "${STEPS:-10}" \
      --run-in "$r" --no-example-sph --scenes "$s" ${EXTRA:-} --json "$OUT/s32_${TAG:-table}_$s.json" \
      2>"$OUT/s32_${TAG:-table}_${s}_err.log" | grep -v "^|---" | tee "$OUT/s32_${TAG:-table}_$s.md"
    pack
  done
else
  shift
  ICE_MELT_TEST_DEVICE=cuda:0 timeout 400 python3 -m pytest -q "$@" -p no:cacheprovider >"$OUT/s32_tests.log" 2>&1
  tail -3 "$OUT/s32_tests.log"
  pack
fi
