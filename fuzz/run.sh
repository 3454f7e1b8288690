#!/usr/bin/env bash
# Runs every fuzz target for SECONDS each (default 60) and prints, per target, the
# executions, the corpus size reached and the crashes found (files under
# fuzz/artifacts/<target>/). Needs a nightly toolchain and cargo-fuzz
# (`cargo install cargo-fuzz`). The seeds in fuzz/corpus/<target>/ are read, not
# changed: new inputs libFuzzer finds go to fuzz/corpus-work/<target>/.
#   fuzz/run.sh 120            # every target, two minutes each
#   fuzz/run.sh 30 remesh      # one target
#   JOBS=1 RSS_MB=2048 fuzz/run.sh 60
set -euo pipefail
cd "$(dirname "$0")"
SECONDS_EACH=${1:-60}
shift || true
RSS_MB=${RSS_MB:-2048}
if [ $# -gt 0 ]; then
  TARGETS=("$@")
else
  mapfile -t TARGETS < <(sed -n 's/^name = "\(.*\)"$/\1/p' Cargo.toml | grep -v '^cpmesh-fuzz$')
fi
cargo +nightly fuzz build --release "${TARGETS[@]:0:1}" >/dev/null 2>&1 || cargo +nightly fuzz build --release
printf '%-18s %12s %10s %8s %s\n' target executions exec/s crashes corpus
for t in "${TARGETS[@]}"; do
  mkdir -p "corpus-work/$t" "artifacts/$t"
  log=$(mktemp)
  before=$(ls "artifacts/$t" | wc -l)
  # -timeout: an input that takes 10 s to parse is a hang worth a report; -rss_limit_mb:
  # the caps of fuzz_entry keep every input far below it.
  # remesh and solve remesh or solve up to 5 000 faces per input: under the address
  # sanitizer and coverage tracing a seed of 40 faces took 25 s on the loaded 2-core
  # machine (1-2 s in a release build), so 10 s would report slow seeds as hangs.
  case "$t" in remesh | solve) timeout=120 ;; *) timeout=10 ;; esac
  cargo +nightly fuzz run --release "$t" "corpus-work/$t" "corpus/$t" -- \
    -max_total_time="$SECONDS_EACH" -timeout="$timeout" -rss_limit_mb="$RSS_MB" \
    -print_final_stats=1 >"$log" 2>&1 || true
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  after=$(ls "artifacts/$t" | wc -l)
  size=$(ls "corpus-work/$t" | wc -l)
  printf '%-18s %12s %10s %8s %s\n' "$t" "${execs:-?}" "${rate:-?}" "$((after - before))" "$size"
  if [ "$after" -gt "$before" ]; then
    grep -m3 -E "panicked|ERROR: libFuzzer|SUMMARY" "$log" | sed 's/^/    /'
  fi
  rm -f "$log"
done
