#!/usr/bin/env bash
# The fuzzing campaign (docs/RELIABILITY.md): build the seed corpora, run each target for
# SECONDS on the nightly toolchain, one job at a time, and print per target the executions,
# libFuzzer's coverage (cov:, ft:) and any crash, timeout or OOM file. Exits 1 on a finding.
#
#   scripts/fuzz.sh [--smoke] [SECONDS=60] [TARGET...]    (default: every target)
#
# --smoke is what CI runs: 30 s per target. RUNS=N also stops a target after N executions
# (whichever comes first), as the 10^7-execution campaign does. Targets run under `nice`.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD

ALL_TARGETS=(read_log rig_toml model_file effects_toml)
SECONDS_PER=60
TARGETS=()
for a in "$@"; do
    case $a in
        --smoke) SECONDS_PER=30 ;;
        -h | --help) sed -n '2,9p' "$0"; exit 0 ;;
        *[!0-9]*) TARGETS+=("$a") ;;
        *) SECONDS_PER=$a ;;
    esac
done
[ ${#TARGETS[@]} -eq 0 ] && TARGETS=("${ALL_TARGETS[@]}")

# --- tools --------------------------------------------------------------------------------
if ! command -v cargo-fuzz >/dev/null 2>&1; then
    echo "== installing cargo-fuzz (cargo install cargo-fuzz --locked)"
    cargo install cargo-fuzz --locked
fi
if ! rustup toolchain list | grep -q '^nightly'; then
    echo "== no nightly toolchain; installing it (rustup toolchain install nightly --profile minimal)"
    rustup toolchain install nightly --profile minimal || {
        echo "error: cargo-fuzz needs the nightly toolchain and it could not be installed." >&2
        echo "  Install it by hand (rustup toolchain install nightly --profile minimal) and rerun." >&2
        exit 2
    }
fi

# --- seed corpora -------------------------------------------------------------------------
# Small files only: libFuzzer's input length follows the largest seed, and small inputs run fast.
cargo build --release --locked --quiet --bin sysid
SYSID=$ROOT/target/release/sysid
CORPUS=$ROOT/fuzz/corpus
SEEDS=$(mktemp -d)
trap 'rm -rf "$SEEDS"' EXIT

# Every writer style synth has, each flag at least once (sysid synth --help, "Log style").
STYLES=(
    ""
    "--delimiter semicolon --decimal-comma"
    "--delimiter tab --decimal-comma --encoding windows-1252"
    "--quoted --crlf"
    "--inline-units --no-metadata"
    "--encoding utf-8-bom --compressive"
    "--units ms,m,kN,bar"
    "--units s,in,lbf,psi --delimiter tab"
    "--units s,mm,N,MPa --delimiter semicolon --quoted"
    "--units s,mm,N,Pa --inline-units --crlf"
)
SMALL="--pump-speeds 10 --pump-start 0 --pump-target 40 --actuator-pressures 150 --transient-pressures 150"
i=0
for style in "${STYLES[@]}"; do
    i=$((i + 1))
    # shellcheck disable=SC2086 # the style and the sizes are lists of flags
    "$SYSID" synth "$SEEDS/set$i" --seed "$i" $SMALL $style >/dev/null
done
# one set that every fit can run on, for the model files: it holds every effect fitted
# below (a fit of an effect the data lack may end outside its bounds and write nothing)
"$SYSID" synth "$SEEDS/fitset" --seed 99 --effects pump.seal-friction,pump.leak=300,transient.valve-delay \
    --pump-speeds 10 --pump-start 0 --pump-target 120 --actuator-pressures 100,200 \
    --transient-pressures 100,200 >/dev/null

seed_read_log() {
    local out=$CORPUS/read_log n=0
    find "$ROOT/tests/data" -type f ! -name '*.md' -size -64k -exec cp {} "$out/" \;
    find "$ROOT/data" -name '*.csv' | while read -r f; do
        n=$((n + 1)); head -n 40 "$f" >"$out/data-$n-$(basename "$f")"
    done
    find "$SEEDS"/set* -name '*.csv' | while read -r f; do
        n=$((n + 1)); head -n 40 "$f" >"$out/synth-$n-$(basename "$f")"
    done
}
seed_rig_toml() {
    local out=$CORPUS/rig_toml
    cp "$ROOT/data/rig.toml" "$out/data-rig.toml"
    for d in "$SEEDS"/*/; do cp "$d/rig.toml" "$out/synth-$(basename "$d")-rig.toml"; done
}
seed_model_file() {
    local out=$CORPUS/model_file fits=$SEEDS/fits
    find "$ROOT/fits" -name '*.json' | while read -r f; do
        cp "$f" "$out/shipped-$(basename "$(dirname "$f")")-$(basename "$f")"
    done
    "$SYSID" fit-pump "$SEEDS/fitset" --out "$fits" >/dev/null
    "$SYSID" fit-pump "$SEEDS/fitset" --out "$fits" --model stagewise >/dev/null
    "$SYSID" fit-pump "$SEEDS/fitset" --out "$fits" --effects seal-friction,leak >/dev/null
    "$SYSID" fit-actuator "$SEEDS/fitset" --out "$fits" >/dev/null
    "$SYSID" fit-transient "$SEEDS/fitset" --out "$fits" --effects valve-delay >/dev/null
    for f in "$fits"/*/*.json; do
        cp "$f" "$out/synth-$(basename "$(dirname "$f")")-$(basename "$f")"
    done
}
seed_effects_toml() {
    # the committed seeds (fuzz/seeds/effects_toml) are copied above; and every effect-file
    # block of the README, one file each
    local out=$CORPUS/effects_toml
    awk -v out="$out" '
        /^    \[effects\.[^.\]]*\]$/ { n++; f = out "/readme-" n ".toml" }
        /^    / && f { sub(/^    /, ""); print > f; next }
        { f = "" }' "$ROOT/README.md"
}

echo "== seed corpora in fuzz/corpus/"
for t in "${TARGETS[@]}"; do
    mkdir -p "$CORPUS/$t"
    # the committed seeds and the regression inputs of this target
    for d in "$ROOT/fuzz/seeds/$t" "$ROOT/tests/data/fuzz/$t"; do
        if [ -d "$d" ]; then find "$d" -type f -exec cp {} "$CORPUS/$t/" \;; fi
    done
    "seed_$t"
    echo "   $t: $(find "$CORPUS/$t" -type f | wc -l) files"
done

# --- run ----------------------------------------------------------------------------------
LOGS=$ROOT/fuzz/logs
mkdir -p "$LOGS"
found=0
summary=()
for t in "${TARGETS[@]}"; do
    echo "== $t: ${SECONDS_PER} s${RUNS:+ or $RUNS executions}"
    art=$ROOT/fuzz/artifacts/$t
    mkdir -p "$art"
    before=$(find "$art" -type f | sort)
    log=$LOGS/$t.log
    # -jobs=1 -workers=1: one process at a time; libFuzzer writes its output to fuzz-0.log
    (cd "$LOGS" && rm -f fuzz-0.log && nice -n 10 cargo +nightly fuzz run \
        --fuzz-dir "$ROOT/fuzz" --sanitizer none --debug-assertions "$t" \
        "$CORPUS/$t" -- -max_total_time="$SECONDS_PER" ${RUNS:+-runs=$RUNS} -timeout=10 \
        -jobs=1 -workers=1 -print_final_stats=1 -artifact_prefix="$art/" \
        >"$log.cargo" 2>&1) || true
    cat "$log.cargo" "$LOGS/fuzz-0.log" >"$log" 2>/dev/null || cp "$log.cargo" "$log"
    execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
    last=$(grep -E '^#[0-9]+.*cov: ' "$log" | tail -1)
    cov=$(grep -o 'cov: [0-9]*' <<<"$last" | grep -o '[0-9]*' || true)
    ft=$(grep -o 'ft: [0-9]*' <<<"$last" | grep -o '[0-9]*' || true)
    new=$(comm -13 <(echo "$before") <(find "$art" -type f | sort) | sed '/^$/d')
    if [ -z "${execs:-}" ]; then
        echo "   $t did not run; the last lines of $log:"
        tail -n 20 "$log"
        found=1
    fi
    if [ -n "$new" ]; then
        found=1
        echo "   FOUND in $t (reproduce: cargo +nightly fuzz run $t FILE):"
        sed 's/^/     /' <<<"$new"
    fi
    summary+=("$(printf '%-12s execs %-10s cov %-6s ft %-6s findings %s' "$t" "${execs:-?}" \
        "${cov:-?}" "${ft:-?}" "$(sed '/^$/d' <<<"$new" | wc -l)")")
done

echo "== summary (${SECONDS_PER} s per target; logs in fuzz/logs/)"
printf '   %s\n' "${summary[@]}"
exit $found
