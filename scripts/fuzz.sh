#!/usr/bin/env bash
# Runs every cargo-fuzz target in fuzz/ for SECONDS each, one after the other, one job
# each, and prints executions, coverage and crashes per target. Exits 1 when any target
# found a crash (its input is in fuzz/artifacts/TARGET/), 2 on a usage or build error.
#
#   scripts/fuzz.sh SECONDS [TARGET...]
#
# Needs the nightly toolchain and cargo-fuzz (`cargo install cargo-fuzz`). The seeds in
# fuzz/corpus/TARGET are read, never written: what the campaign adds goes to
# fuzz/work/TARGET (kept between runs, not committed). Logs: fuzz/logs/TARGET.log.
# FUZZ_BUILD_FLAGS (default `-s none -a`: no sanitizer, debug assertions and overflow
# checks on) and FUZZ_ARGS (extra libFuzzer flags) override the defaults.
set -uo pipefail

if [[ $# -lt 1 || ! $1 =~ ^[0-9]+$ || $1 -eq 0 ]]; then
    echo "usage: $0 SECONDS [TARGET...]" >&2
    exit 2
fi
seconds=$1
shift
cd "$(dirname "$0")/../fuzz" || exit 2
read -r -a build_flags <<<"${FUZZ_BUILD_FLAGS:--s none -a}"
read -r -a extra <<<"${FUZZ_ARGS:-}"

if [[ $# -gt 0 ]]; then
    targets=("$@")
else
    mapfile -t targets < <(cargo +nightly fuzz list)
fi
mkdir -p logs
if ! cargo +nightly fuzz build "${build_flags[@]}" >logs/build.log 2>&1; then
    tail -30 logs/build.log >&2
    exit 2
fi

# Per-target libFuzzer options: the longest input, and a dictionary when there is one.
options_for() {
    case $1 in
        detector_process) echo "-max_len=12000" ;;
        mcap | osm) echo "-max_len=16384" ;;
        *) echo "" ;;
    esac
    [[ -f dict/$1.dict ]] && echo "-dict=dict/$1.dict"
}

failed=0
printf '%-18s %8s %12s %9s %7s %7s %s\n' target seconds executions exec/s cov ft result
for target in "${targets[@]}"; do
    mkdir -p "work/$target" "corpus/$target"
    log="logs/$target.log"
    read -r -a opts <<<"$(options_for "$target" | tr '\n' ' ')"
    cargo +nightly fuzz run "${build_flags[@]}" "$target" "work/$target" "corpus/$target" -- \
        -max_total_time="$seconds" -timeout=30 -print_final_stats=1 "${opts[@]}" "${extra[@]}" \
        >"$log" 2>&1
    status=$?
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
    secs=$(sed -n 's/^Done [0-9]* runs in \([0-9]*\) second.*/\1/p' "$log" | tail -1)
    last=$(grep -E '^#[0-9]+' "$log" | tail -1)
    cov=$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<<"$last")
    ft=$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<<"$last")
    runs=${runs:-$(sed -n 's/^#\([0-9]*\).*/\1/p' <<<"$last")}
    rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
    rate=${rate:-0}
    # After a crash libFuzzer prints no `Done` line: the time from the runs and the rate.
    secs=${secs:-$((${runs:-0} / (rate > 0 ? rate : 1)))}
    if [[ $status -eq 0 ]]; then
        result=ok
    else
        result="CRASH (exit $status, see $log and artifacts/$target/)"
        failed=1
    fi
    printf '%-18s %8s %12s %9s %7s %7s %s\n' "$target" "$secs" "${runs:-?}" "$rate" \
        "${cov:-?}" "${ft:-?}" "$result"
done
exit $failed
