# Sourced by a session's GPU script (bench/gpu_s*.sh): outputs go to /tmp/o, and pack() tars
# everything so far into one file under the device tool's $OUT, so a run cut short at its time
# limit still returns what it finished (the tool fetches files, not folders of many);
# before_after runs the paper scenes' before/after pair, ab bench_ab.py's switch on one run.
set -uo pipefail
REAL=$OUT
OUT=/tmp/o
mkdir -p "$OUT"
export OUT
pack() {
  tar czf /tmp/all.tgz -C "$OUT" . && cp /tmp/all.tgz "$REAL/all.tgz"
}

before_after() {  # TAG RUN_IN DEFAULT_SCENES: bench_paper.py --fast from the tree in .before, then from this one
  # (example_sph beside the after run) into $OUT/TAG_{before,after}.{json,md}, packed after each;
  # STEPS, SCENES and BENCH_TIMEOUT from the environment
  local tag=$1 run_in=$2 scenes=$3 t r x
  for t in before after; do
    r=$PWD; x=(--no-example-sph)
    [ "$t" = before ] && r=$PWD/.before
    [ "$t" = after ] && x=()
    (cd "$r" && PYTHONPATH=/tmp/site:/tmp/site2:$r timeout "${BENCH_TIMEOUT:-150}" python3 bench/bench_paper.py --device cuda:0 \
       --fast --steps "${STEPS:-5}" --run-in "$run_in" "${x[@]}" --scenes "${SCENES:-$scenes}" \
       --json "$OUT/${tag}_$t.json" 2>"$OUT/${tag}_${t}_err.log" | grep -v "^|---" | tee "$OUT/${tag}_$t.md")
    pack
  done
}

ab() {  # TAG SWITCH DEFAULT_SCENES: bench_ab.py (one run of each scene, the switch's settings in turn)
  # into $OUT/TAG_ab_SWITCH.{md,json}, packed after; SCENES, RUN_IN and BENCH_TIMEOUT from the environment
  local tag=$1 switch=$2 scenes=$3
  PYTHONPATH=/tmp/site:/tmp/site2:$PWD timeout "${BENCH_TIMEOUT:-400}" python3 bench/bench_ab.py --device cuda:0 \
    --switch "$switch" --scenes "${SCENES:-$scenes}" --run-in "${RUN_IN:-20}" \
    --json "$OUT/${tag}_ab_$switch.json" 2>"$OUT/${tag}_ab_err.log" | tee "$OUT/${tag}_ab_$switch.md"
  pack
}

trees() {  # TAG RUN_IN DEFAULT_SCENES TREE...: bench_paper.py --fast (no example_sph) from each tree in
  # turn (NAME: the worktree .NAME carried beside this one; after: this tree) into
  # $OUT/TAG_TREE.{json,md}, packed after each; STEPS, SCENES and BENCH_TIMEOUT from the environment
  local tag=$1 run_in=$2 scenes=$3 t r
  shift 3
  for t in "$@"; do
    r=$PWD/.$t; [ "$t" = after ] && r=$PWD
    (cd "$r" && PYTHONPATH=/tmp/site:/tmp/site2:$r timeout "${BENCH_TIMEOUT:-150}" python3 bench/bench_paper.py --device cuda:0 \
       --fast --steps "${STEPS:-5}" --run-in "$run_in" --no-example-sph --scenes "${SCENES:-$scenes}" \
       --json "$OUT/${tag}_$t.json" 2>"$OUT/${tag}_${t}_err.log" | grep -v "^|---" | tee "$OUT/${tag}_$t.md")
    pack
  done
}

ab_scenes() {  # TAG OPTION VALUES S:R,...: for each scene S, bench_paper.py --fast with OPTION (a Solver switch,
  # NAME, or a scene setting, set:KEY) at each of VALUES (comma-separated) in turn, one after the other in
  # this call: STEPS (10) timed steps after R (RUN_IN, 45), into $OUT/TAG_S_VALUE.{json,md}, packed after
  # each; the first run of a fresh machine compiles the kernels (FIRST_TIMEOUT, then BENCH_TIMEOUT)
  local tag=$1 opt=$2 values=$3 item s r v t=${FIRST_TIMEOUT:-220} arg
  for item in ${4//,/ }; do
    s=${item%%:*}; r=${item#*:}; [ "$r" = "$item" ] && r=${RUN_IN:-45}
    for v in ${values//,/ }; do
      if [ "${opt#set:}" != "$opt" ]; then arg=(--set "${opt#set:}=$v"); else arg=(--switch "$opt=$v"); fi
      timeout "$t" python3 bench/bench_paper.py --device cuda:0 --fast --steps "${STEPS:-10}" \
        --run-in "$r" --no-example-sph --scenes "$s" "${arg[@]}" ${EXTRA:-} \
        --json "$OUT/${tag}_${s}_$v.json" 2>"$OUT/${tag}_${s}_${v}_err.log" | grep -v "^|---" | tee "$OUT/${tag}_${s}_$v.md"
      pack
      t=${BENCH_TIMEOUT:-130}
    done
  done
}

unpack() {  # Warp (the two parts of .devwarp/a, the first copied to /tmp/devwarp/a by a first call) into
  # /tmp/site and the wheels into /tmp/site2, once a machine; then the card's name into $OUT/gpu.txt
  mkdir -p /tmp/site && [ -d /tmp/site/warp ] || { cat /tmp/devwarp/a .devwarp/b | xz -dc | tar -C /tmp/site -xf - && \
    pip install -q --no-index --no-deps --target /tmp/site2 .devwheels/*.whl >/dev/null 2>&1; }
  nvidia-smi --query-gpu=name,driver_version --format=csv,noheader | tee "$OUT/gpu.txt"
}
