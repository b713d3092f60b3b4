#!/usr/bin/env bash
# cargo-fuzz (libFuzzer) runs of aris's fuzz targets. Not part of CI (CI runs the stable
# harness, crates/aris-fuzz/tests/stable_fuzz.rs, through `cargo test --workspace`).
#
#   scripts/fuzz.sh                       # every target, 1e6 executions each
#   scripts/fuzz.sh parse_model           # one target, 1e6 executions
#   RUNS=0 SECONDS_MAX=300 scripts/fuzz.sh analyses   # time-boxed instead (RUNS=0: no limit)
#   KEEP_GOING=1 scripts/fuzz.sh parse_model  # fork mode: record crashes, do not stop at the first
#
# Installs cargo-fuzz (`cargo install cargo-fuzz`) if it is missing. Runs on the stable
# toolchain with RUSTC_BOOTSTRAP=1 and `-s none` (no sanitizer); FUZZ_NIGHTLY=1 uses
# `cargo +nightly fuzz` with cargo-fuzz's default sanitizer instead. Corpus dirs fuzz/corpus/<target> are seeded from
# examples/ on every run; crashes land in fuzz/artifacts/<target>/ and are reproduced with
# `scripts/fuzz.sh <target> fuzz/artifacts/<target>/crash-...` or, on stable, with
# ARIS_FUZZ_REPLAY=FILE cargo test -p aris-fuzz --test stable_fuzz stable_fuzz -- --nocapture
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS="${RUNS:-1000000}"
SECONDS_MAX="${SECONDS_MAX:-0}"
JOBS="${JOBS:-1}"

if ! cargo fuzz --version >/dev/null 2>&1; then
    echo "== installing cargo-fuzz (cargo install cargo-fuzz)"
    cargo install cargo-fuzz --locked
fi
if [[ "${FUZZ_NIGHTLY:-0}" == 1 ]]; then
    FUZZ=(cargo +nightly fuzz)
    SAN=()
else
    # Stable: let it accept the -Z flags cargo-fuzz passes; no sanitizer (stable cannot build
    # one, and the code under test is safe Rust: the oracle, not ASan, finds its bugs).
    export RUSTC_BOOTSTRAP=1
    FUZZ=(cargo fuzz)
    SAN=(-s none)
fi
export CARGO_BUILD_JOBS="${CARGO_BUILD_JOBS:-2}"

seed() {
    local t="$1" dir="fuzz/corpus/$1"
    mkdir -p "$dir"
    for f in examples/*.toml; do
        case "$t" in
            system_file) [[ "$f" == *five-axis* ]] || continue ;;
        esac
        cp "$f" "$dir/seed-$(basename "$f")"
    done
}

run() {
    local t="$1"; shift
    seed "$t"
    local args=(-max_len=16384 -timeout=30 -rss_limit_mb=4096 -print_final_stats=1)
    [[ "$RUNS" != 0 ]] && args+=(-runs="$RUNS")
    [[ "$SECONDS_MAX" != 0 ]] && args+=(-max_total_time="$SECONDS_MAX")
    [[ "$t" == parse_model ]] && args+=(-dict=fuzz/toml.dict)
    if [[ "${KEEP_GOING:-0}" == 1 ]]; then
        # While known defects are unfixed, a run would stop at the first one: fork mode
        # writes every crash to fuzz/artifacts/<target>/ and goes on.
        args+=(-fork="$JOBS" -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1)
    elif [[ "$JOBS" != 1 ]]; then
        args+=(-jobs="$JOBS" -workers="$JOBS")
    fi
    echo "== cargo fuzz run $t (${args[*]})"
    "${FUZZ[@]}" run "${SAN[@]}" --release "$t" "fuzz/corpus/$t" "$@" -- "${args[@]}"
}

if [[ $# -ge 1 ]]; then
    t="$1"; shift
    if [[ $# -ge 1 ]]; then
        # Reproduce: run the target on the given inputs only.
        "${FUZZ[@]}" run "${SAN[@]}" --release "$t" "$@"
    else
        run "$t"
    fi
else
    for t in parse_model system_file analyses; do run "$t"; done
fi
