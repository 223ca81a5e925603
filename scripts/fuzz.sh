#!/usr/bin/env bash
# Long fuzz runs of the parsers (issue #13): every proptest target in omobot-*/tests/fuzz_*.rs (the
# serial codecs, LD19, motor CSV, omobot.yaml, map PGM/YAML, landmarks/people JSON, camera YAML,
# scan JSON, image bytes), each run again and again with a large PROPTEST_CASES and fresh random
# seeds for its share of MINUTES. Prints per target: runs, cases, minutes, panics and other
# failures; each failing run's output (with proptest's minimal failing input) is kept in the log
# folder. Exits non-zero when anything failed.
#
#   scripts/fuzz.sh MINUTES        (default 10; the build before it is not counted)
#
# FUZZ_PROFILE=test (default: the test profile — overflow checks on, the build cache shared with
# `cargo test`) or release. FUZZ_LOG_DIR (default target/fuzz-logs). PROPTEST_MAX_SHRINK_TIME bounds
# the shrinking of a failure (default 60000 ms).
set -euo pipefail
cd "$(dirname "$0")/.."

MINUTES=${1:-10}
PROFILE=${FUZZ_PROFILE:-test}
LOG_DIR=${FUZZ_LOG_DIR:-target/fuzz-logs}
export PROPTEST_MAX_SHRINK_TIME=${PROPTEST_MAX_SHRINK_TIME:-60000}
case "$MINUTES" in '' | *[!0-9.]*) echo "usage: scripts/fuzz.sh MINUTES" >&2; exit 2 ;; esac
mkdir -p "$LOG_DIR"
LOG_DIR=$(cd "$LOG_DIR" && pwd)

# --- build every fuzz test binary once (sources edited during the run do not matter) ----------
bins=() crates=()
for file in omobot-*/tests/fuzz_*.rs; do
  crate=${file%%/*}
  name=$(basename "$file" .rs)
  echo "building $crate --test $name ($PROFILE profile)" >&2
  exe=$(cargo test --profile "$PROFILE" -p "$crate" --test "$name" --no-run --message-format=json \
    | grep -o '"executable":"[^"]*"' | tail -n 1 | sed 's/"executable":"\(.*\)"/\1/')
  [ -x "$exe" ] || { echo "no test binary for $file" >&2; exit 1; }
  bins+=("$exe") crates+=("$crate")
done

# --- targets: test names without their kind suffix (ld19_mutated → ld19) ----------------------
targets=() target_bin=() target_crate=()
for i in "${!bins[@]}"; do
  for t in $("${bins[$i]}" --list --format=terse 2>/dev/null | sed -n 's/: test$//p' \
      | sed -E 's/_(arbitrary|mutated|round_trip|bounded_lines)$//' | sort -u); do
    targets+=("$t") target_bin+=("${bins[$i]}") target_crate+=("${crates[$i]}")
  done
done
n=${#targets[@]}
budget_ms=$(awk -v m="$MINUTES" -v n="$n" 'BEGIN { printf "%d", m * 60000 / n }')
echo "fuzzing $n targets for $MINUTES min (${budget_ms} ms each); logs in $LOG_DIR" >&2

now_ms() { date +%s%3N; }
rows=() total_cases=0 total_panics=0 total_other=0 total_ms=0
for i in "${!targets[@]}"; do
  t=${targets[$i]} bin=${target_bin[$i]} crate=${target_crate[$i]}
  runs=0 cases=0 panics=0 other=0 chunk=2000
  start=$(now_ms)
  while :; do
    elapsed=$(( $(now_ms) - start ))
    left=$(( budget_ms - elapsed ))
    (( left > 0 )) || break
    run_start=$(now_ms)
    log="$LOG_DIR/$t.run$runs.log"
    # A run that outlives its share by 5 minutes is stopped and counted as a hang (an "other" failure).
    rc=0
    (cd "$crate" && PROPTEST_CASES=$chunk timeout "$(( left / 1000 + 300 ))" "$bin" "${t}_" >"$log" 2>&1) || rc=$?
    run_ms=$(( $(now_ms) - run_start ))
    passed=$(sed -n 's/^test result: [A-Za-z]*\. \([0-9]*\) passed.*/\1/p' "$log" | tail -n 1)
    # Cases of the passing properties, plus those a failing property got through before failing.
    done_before_fail=$(sed -n 's/^[[:space:]]*successes: \([0-9]*\)$/\1/p' "$log" | awk '{ s += $1 } END { print s + 0 }')
    cases=$(( cases + chunk * ${passed:-0} + done_before_fail ))
    runs=$(( runs + 1 ))
    if (( rc == 0 )); then
      rm -f "$log"
    elif (( rc == 124 )); then
      other=$(( other + 1 ))
      echo "  $t: hang (stopped after $(( run_ms / 1000 )) s), see $log" >&2
    else
      p=$(grep -c '^Test failed: panic:' "$log" || true)
      f=$(grep -c '^Test failed' "$log" || true)
      # A failing binary without a proptest verdict (a crash, an abort) counts as a panic.
      (( f > 0 )) || { p=1; f=1; }
      panics=$(( panics + p )) other=$(( other + f - p ))
      echo "  $t: failure, see $log" >&2
    fi
    # Next run: about 20 s (the rate varies, so short runs keep the share), or what is left of it.
    left=$(( budget_ms - ($(now_ms) - start) ))
    chunk=$(awk -v c="$chunk" -v ms="$run_ms" -v left="$left" 'BEGIN {
      goal = (left < 20000 ? left : 20000); if (ms < 1) ms = 1
      c = int(c * goal / ms); if (c < 100) c = 100; if (c > 100000000) c = 100000000; print c }')
  done
  target_ms=$(( $(now_ms) - start )) total_ms=$(( total_ms + $(now_ms) - start ))
  minutes=$(awk -v ms="$target_ms" 'BEGIN { printf "%.2f", ms / 60000 }')
  rows+=("$(printf '%-14s %-14s %6d %14d %8s %7d %7d' "$t" "$crate" "$runs" "$cases" "$minutes" "$panics" "$other")")
  total_cases=$(( total_cases + cases )) total_panics=$(( total_panics + panics )) total_other=$(( total_other + other ))
  echo "  $t: $cases cases in $minutes min, $panics panics, $other other failures" >&2
done

printf '\n%-14s %-14s %6s %14s %8s %7s %7s\n' target crate runs cases minutes panics other
printf '%s\n' "${rows[@]}"
printf '%-14s %-14s %6s %14d %8s %7d %7d\n' total "" "" "$total_cases" "$(awk -v ms="$total_ms" 'BEGIN { printf "%.2f", ms / 60000 }')" \
  "$total_panics" "$total_other"
(( total_panics + total_other == 0 ))
