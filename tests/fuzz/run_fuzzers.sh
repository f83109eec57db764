#!/bin/bash
# Runs each libFuzzer target for SECONDS on its committed seed corpus
# (tests/fuzz/corpus/<target>/, read only) plus the entries it found before
# (BUILD/fuzz-corpus/<target>/, where new entries go). One target at a time.
# Crashes, leaks, timeouts and broken invariants land in
# BUILD/fuzz-artifacts/<target>/; any of them fails the run.
# Usage: run_fuzzers.sh BUILD SECONDS TARGET...
set -u
build=$1
seconds=$2
shift 2
here=$(cd "$(dirname "$0")" && pwd)

# Longest input per target: the command stream must be able to carry a line
# over the 4 KiB limit and enough requests to hit the 64 KiB output bound.
declare -A max_len=([config]=8192 [scenario]=8192 [command]=8192 [can]=4096)
declare -A dict=([config]=config.dict [scenario]=config.dict [command]=command.dict)

failed=()
summary=()
for t in "$@"; do
  bin=$build/tests/fuzz/fuzz_$t
  out=$build/fuzz-corpus/$t
  art=$build/fuzz-artifacts/$t
  log=$build/fuzz-logs/$t.log
  mkdir -p "$out" "$art" "$(dirname "$log")"
  args=(-max_total_time="$seconds" -max_len="${max_len[$t]:-4096}" -timeout=25 -rss_limit_mb=2048
        -print_final_stats=1 -artifact_prefix="$art/")
  [ -n "${dict[$t]:-}" ] && args+=(-dict="$here/${dict[$t]}")
  echo "fuzz: $t for ${seconds}s (log $log)"
  "$bin" "${args[@]}" "$out" "$here/corpus/$t" >"$log" 2>&1
  rc=$?
  done_line=$(grep -E '^#[0-9]+[[:space:]]+DONE' "$log" | tail -1)
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log")
  cov=$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<<"$done_line")
  ft=$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<<"$done_line")
  corp=$(sed -n 's/.* corp: \([^ ]*\).*/\1/p' <<<"$done_line")
  line="$t: rc $rc, ${execs:-?} execs, ${rate:-?} exec/s, cov ${cov:-?}, ft ${ft:-?}, corpus ${corp:-?} (entries/size)"
  summary+=("$line")
  if [ "$rc" -ne 0 ] || [ -z "$done_line" ]; then
    failed+=("$t")
    echo "fuzz: $t FAILED (rc $rc); the end of its log:"
    tail -40 "$log"
    ls -l "$art"
  fi
done

echo "fuzz summary ($(date -u +%FT%TZ), nproc $(nproc), $(uname -r), ${seconds}s per target):"
printf '  %s\n' "${summary[@]}"
if [ ${#failed[@]} -ne 0 ]; then
  echo "fuzz: failed: ${failed[*]} (inputs in $build/fuzz-artifacts/)"
  exit 1
fi
