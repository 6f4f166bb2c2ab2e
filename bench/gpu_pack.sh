# Sourced by a session's GPU script (bench/gpu_s*.sh): outputs go to /tmp/o, and pack() tars
# everything so far into one file under the device tool's $OUT, so a run cut short at its time
# limit still returns what it finished (the tool fetches files, not folders of many).
set -uo pipefail
REAL=$OUT
OUT=/tmp/o
mkdir -p "$OUT"
export OUT
pack() {
  tar czf /tmp/all.tgz -C "$OUT" . && cp /tmp/all.tgz "$REAL/all.tgz"
}
