#!/usr/bin/env bash
# The soak (docs/RELIABILITY.md): N simulated data sets of random rigs, effects and log
# styles, each fitted (pump, actuator, transient), diagnosed, refitted with one more effect
# and validated, PARALLEL at a time, every fit writing into ONE shared fits/ folder.
#
#   scripts/soak.sh [N=200] [PARALLEL=4]        SOAK_SEED=S picks the random plan (default 1)
#                                               SOAK_DIR=D keeps the work there (default: a temp dir)
#
# Fails (exit 1) on: a panic (exit 101 or "panicked" on stderr), an exit other than 0/1/2,
# an exit 1/2 without an `error:` line, a model file that does not load, a temporary file
# left behind, a gap or duplicate among a kind's versions, or a refit whose version is not
# above its parent's. Exit 1 or 2 with a clear message on unfittable random data is
# counted and reported, not a failure.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
N=${1:-200}
PARALLEL=${2:-4}

cargo build --release --locked --quiet --bin sysid --example check_fits
SYSID=$ROOT/target/release/sysid
WORK=${SOAK_DIR:-$(mktemp -d /tmp/sysid-soak.XXXXXX)}
mkdir -p "$WORK"
FITS=$WORK/fits
echo "== soak: $N data sets, $PARALLEL at a time, into $FITS"

# --- the plan: one line per data set, drawn by one awk so that SOAK_SEED replays it -------
# (bash reseeds $RANDOM in every subshell, so draws in $(...) would not replay.)
# Per set: the noise seed; 0-2 effects per kind from the catalogue at nominal magnitude
# (a repeat collapses); a rig within +-10 % of nominal; a log style and a noise scale.
PLAN=$WORK/plan.txt
awk -v n="$N" -v seed="${SOAK_SEED:-1}" 'BEGIN {
    srand(seed)
    split("pump actuator transient", kinds)
    nk[1] = split("seal-friction viscous-friction dead-volume valve-cracking polytropic leak", f1)
    nk[2] = split("seal-friction viscous-friction dead-volume polytropic leak", f2)
    nk[3] = split("valve-delay pressure-dependence line-resonance", f3)
    ns = split("|--delimiter semicolon --decimal-comma|--delimiter tab --encoding windows-1252|" \
        "--quoted --crlf|--inline-units --no-metadata|--encoding utf-8-bom --compressive|" \
        "--units ms,m,kN,bar|--units s,in,lbf,psi|--units s,mm,N,MPa --quoted|" \
        "--delimiter tab --decimal-comma --inline-units", styles, "|")
    split("0.5 1 2", noise)
    nrig = split("V_t=200 bore1=14 bore2=17 bore_pa=32.5 f_n=30 zeta=0.3", rig, " ")
    for (i = 1; i <= n; i++) {
        e = ""
        for (k = 1; k <= 3; k++) for (j = int(rand() * 3); j > 0; j--) {
            m = 1 + int(rand() * nk[k])
            e = e (e == "" ? "" : ",") kinds[k] "." (k == 1 ? f1[m] : k == 2 ? f2[m] : f3[m])
        }
        r = ""
        for (j = 1; j <= nrig; j++) {
            split(rig[j], kv, "=")
            r = r (j > 1 ? "," : "") sprintf("%s=%.4g", kv[1], kv[2] * (0.9 + 0.2 * rand()))
        }
        printf "%d\t%d\t%s\t%s\t%s --noise-scale %s\n", i, int(rand() * 2^31), (e == "" ? "-" : e), r,
            styles[1 + int(rand() * ns)], noise[1 + int(rand() * 3)]
    }
}' >"$PLAN"

# --- one data set ---------------------------------------------------------------------------
# Each step appends "set step exit-code class [model-file]" to $WORK/steps.txt.
run_step() { # SET STEP CMD...: run, classify, keep stderr
    local set=$1 step=$2; shift 2
    local err=$WORK/err/$set.$step out=$WORK/out/$set.$step code=0 class
    "$@" >"$out" 2>"$err" || code=$?
    case $code in
        0) class=ok ;;
        101) class=panic ;;
        1 | 2)
            if grep -q '^error: ' "$err"; then class=refused-$code
            elif [ $code = 1 ] && grep -q '^FAIL ' "$out"; then class=check-failed # validate
            else class=unclear-$code; fi ;;
        *) class=crash-$code ;;
    esac
    grep -q panicked "$err" && class=panic
    local file=-
    [ $code = 0 ] && file=$(grep -o '"model_file": *"[^"]*"' "$out" | sed 's/.*: *"//; s/"$//' || true)
    echo "$set $step $code $class ${file:--}" >>"$WORK/steps.txt"
    [ $code = 0 ]
}
one_set() {
    local set=$1 seed=$2 fx=$3 rig=$4 style=$5 d=$WORK/sets/$1
    [ "$fx" = - ] && fx=
    # shellcheck disable=SC2086 # the style is a list of flags
    run_step "$set" synth "$SYSID" synth "$d" --seed "$seed" ${fx:+--effects "$fx"} --rig "$rig" \
        --pump-speeds 10 --pump-start 0 --pump-target 120 --actuator-pressures 100,200 \
        --transient-pressures 100,200 $style || return 0
    local kind first eff
    for kind in pump actuator transient; do
        run_step "$set" "fit-$kind" "$SYSID" "fit-$kind" "$d" --out "$FITS" --json || continue
        first=$(awk -v s="$set" -v k="fit-$kind" '$1 == s && $2 == k { print $5 }' "$WORK/steps.txt")
        run_step "$set" "diagnose-$kind" "$SYSID" diagnose "$first" "$d" --json || true
        # refit with the effect diagnose names, else the kind's first: a second version
        # from the same process, which must come after the first
        eff=$(grep -o '"recommended": *"[^"]*"' "$WORK/out/$set.diagnose-$kind" | sed 's/.*: *"//; s/"$//' || true)
        case $kind in
            pump) eff=${eff:-seal-friction} ;; actuator) eff=${eff:-seal-friction} ;; transient) eff=${eff:-valve-delay} ;;
        esac
        run_step "$set" "refit-$kind" "$SYSID" "fit-$kind" "$d" --from "$first" --add "$eff" \
            --out "$FITS" --json || true
        mkdir -p "$WORK/own/$set/$kind"
        for f in $(awk -v s="$set" -v k="$kind" '$1 == s && $2 ~ ("fit-" k "$") && $5 != "-" { print $5 }' \
            "$WORK/steps.txt"); do ln "$f" "$WORK/own/$set/$kind/"; done
    done
    # the set's own model files, against its own data
    [ -d "$WORK/own/$set" ] && run_step "$set" validate "$SYSID" validate "$WORK/own/$set" || true
}
export -f run_step one_set
export WORK FITS SYSID
mkdir -p "$WORK/err" "$WORK/out" "$WORK/sets"
: >"$WORK/steps.txt"

started=$(date +%s)
tr '\t' '\037' <"$PLAN" | xargs -P "$PARALLEL" -L 1 -d '\n' bash -c \
    'IFS=$'"'"'\037'"'"' read -r a b c d e <<<"$0"; one_set "$a" "$b" "$c" "$d" "$e"'
wall=$(($(date +%s) - started))

# --- checks ---------------------------------------------------------------------------------
fail=0
echo "== steps by outcome"
awk '{ n[$2 " " $4]++ } END { for (k in n) printf "   %-28s %d\n", k, n[k] }' "$WORK/steps.txt" | sort
echo "== validate's failed checks (first of each kind)"
cat "$WORK"/out/*.validate 2>/dev/null | { grep '^FAIL ' || true; } | sed -E 's#^FAIL [^:]*/own/[0-9]+/##; s/-?[0-9][0-9.e-]*/#/g' |
    sort | uniq -c | sort -rn | head -n 12 | sed 's/^/  /'
bad=$(awk '$4 == "panic" || $4 ~ /^(unclear|crash)/' "$WORK/steps.txt")
if [ -n "$bad" ]; then
    fail=1
    echo "== FAIL: panics or unclear exits (stderr in $WORK/err/SET.STEP):"
    sed 's/^/   /' <<<"$bad"
fi
echo "== refused with a message (first line of each kind of message)"
awk '$4 ~ /^refused/ { print $1 "." $2 }' "$WORK/steps.txt" | while read -r f; do
    { grep -m1 '^error: ' "$WORK/err/$f" || true; } | sed -E 's#/[^ ]*/sets/[0-9]+#SET#g; s/[0-9.]+/#/g'
done | sort | uniq -c | sort -rn | head -n 12 | sed 's/^/  /'

echo "== versions in the shared fits/"
"$ROOT/target/release/examples/check_fits" "$FITS" | sed 's/^/   /' || fail=1
for kind in pump actuator transient; do
    written=$(awk -v k="$kind" '$2 ~ ("fit-" k "$") && $5 != "-"' "$WORK/steps.txt" | wc -l)
    unique=$(awk -v k="$kind" '$2 ~ ("fit-" k "$") && $5 != "-" { print $5 }' "$WORK/steps.txt" | sort -u | wc -l)
    present=$(find "$FITS/$kind" -name 'v*.json' 2>/dev/null | wc -l)
    echo "   $kind: $written writes reported, $unique distinct paths, $present files"
    if [ "$written" != "$unique" ] || [ "$written" != "$present" ]; then
        fail=1; echo "   FAIL $kind: a write was lost or two fits reported one file"
    fi
done
# each refit's version above its parent's (same process, successive writes)
order=$(awk '$5 != "-" && $2 ~ /fit-/ { k = $2; sub(/^(re)?fit-/, "", k); v = $5; gsub(/.*\/v|\.json/, "", v)
        if ($2 ~ /^fit-/) first[$1 " " k] = v + 0; else if (v + 0 <= first[$1 " " k]) print $1, k, first[$1 " " k], v }' \
    "$WORK/steps.txt")
if [ -n "$order" ]; then fail=1; echo "   FAIL refit versions not above their parent's: $order"; fi

echo "== summary: N=$N PARALLEL=$PARALLEL SOAK_SEED=${SOAK_SEED:-1} wall ${wall} s, work in $WORK"
exit $fail
