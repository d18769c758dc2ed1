#!/usr/bin/env bash
# Speed and memory of sysid beside its yardsticks, in one run on this machine
# (docs/PERFORMANCE.md quotes it; CI does not run it). Takes a few minutes.
#
#   bench/compare.sh [ROWS]      # ROWS of the reading log, default 1000000
#   SYSID=path/to/sysid bench/compare.sh   # measure that binary instead of building one
#
# Every sysid figure is a whole process (start-up, reading, work, output); every python
# yardstick is timed in-process (the interpreter's start-up and imports not counted: the
# yardstick's best case). Each figure is the best of several runs (the 4x and 16x fits:
# one run each); the reading and the fit take turns with their yardsticks, a run of each
# per round, so that both meet the same load. Each line prints the figure, its
# yardstick and their ratio (above 1 means sysid is faster or smaller).
#
# read    `sysid inspect --json` on a ROWS-row Bluehill pump log (bench/make_log.py)
#         against polars.read_csv and pandas.read_csv on the same file; the row count and
#         first values sysid reports are checked against polars' first.
# fit     `sysid fit-pump DIR --model boyle --intervals covariance` on a synthesised 2-log
#         pump set of about 150k rows (`sysid synth --kinds pump --instron-hz $PUMP_HZ`),
#         against bench/pump_scipy.py, the same Boyle-law model fitted with scipy's
#         least_squares on the same CSVs: both find the optimum and the Jacobian there
#         (the covariance), nothing more. The default `--intervals auto` adds profile
#         intervals when they cost less than 5x the fit; that is timed on its own line.
#         Then sysid alone at 4x the rows (4x the rate) and 16x (4x the rate, 4x the
#         logs); linear when the time per row stays that of 1x.
# diagnose  whole `sysid diagnose` of the pump fit on the same set, and of a transient
#         fit over 5 logs with line resonance, beside the issue's targets (2 s and 1 s).
# rig     `sysid fit-rig` of a 3-kind set against the kinds' own fits summed (issue 27's
#         target: 1.3x).
# user    a user effect's `fit-pump` (the textbook Stribeck form) against a catalogue fit
#         with as many parameters, without and with a parent, and `diagnose` with three
#         user effects in the effect file against `diagnose` without (issue 25's
#         targets: 2x).
# memory  peak RSS of `fit-pump` on a set of about 1.6M rows (/usr/bin/time -v) beside the
#         size of the parsed columns, rows x 4 channels x 8 bytes (target: at most 4x).
#
# python3 with scipy, pandas and polars comes from pip, GNU time from apt; the script
# installs them when missing.
set -euo pipefail
cd "$(dirname "$0")/.."
ROWS="${1:-1000000}"
# scipy's BLAS (OpenBLAS) on one thread. With a thread per core, its idle workers spin
# for about 0.1 s after each call, and the sysid run that takes its turn right after the
# scipy fit ran on one core instead of two (fit-pump 0.129 s against 0.087 s alone).
# One thread is also the yardstick's faster setting here: the scipy fit took 0.49 s on
# one against 0.76 s on two.
export OPENBLAS_NUM_THREADS=1
PUMP_HZ="${PUMP_HZ:-133}" # the default pump logs (10 and 5 mm/s) hold ~1130 rows per Hz
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT

python3 -c 'import polars, pandas, scipy' 2>/dev/null ||
    python3 -m pip install --quiet --disable-pip-version-check polars pandas scipy
[ -x /usr/bin/time ] || { apt-get update -qq && apt-get install -y -qq time; }
if [ -z "${SYSID:-}" ]; then
    cargo build --release --locked --quiet
    SYSID=target/release/sysid
fi
echo "machine: $(nproc) cores, $(uname -m), load average $(cut -d' ' -f1-3 /proc/loadavg); sysid: $SYSID"

best_of() { # N CMD...: the best wall time in seconds of N runs of CMD, output discarded
    python3 - "$@" <<'EOF'
import subprocess, sys, time
def once(cmd):
    t = time.perf_counter()
    subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
    return time.perf_counter() - t
print(f"{min(once(sys.argv[2:]) for _ in range(int(sys.argv[1]))):.4f}")
EOF
}

line() { # WHAT FIGURE UNIT YARDSTICK-NAME YARDSTICK: one line, ratio = yardstick / figure
    python3 -c 'import sys
what, x, unit, name, y = sys.argv[1:]
x, y = float(x), float(y)
print(f"{what:<44} {x:8.3f} {unit:<3} | {name:<34} {y:8.3f} {unit:<3} | {y / x:6.2f}x")' "$@"
}

peak_rss_mb() { # CMD...: peak resident memory of CMD in MB, from GNU time
    /usr/bin/time -v "$@" 2>&1 >/dev/null | awk -F: '/Maximum resident/ {print $2 / 1000}'
}

rows_of() { # DIR: data rows of every log below DIR
    "$SYSID" inspect "$1" --json | python3 -c 'import json,sys; print(sum(f["rows"] for f in json.load(sys.stdin)["files"] if "rows" in f))'
}

pump_set() { # DIR HZ [COPIES]: a synthesised pump set of COPIES x 2 logs (10 and 5 mm/s);
    # its true rig is not the nominal one that both fits start from, so both have to move
    local speeds starts
    speeds=$(python3 -c "print(','.join(['10,5'] * ${3:-1}))")
    starts=$(python3 -c "print(','.join(['0,100'] * ${3:-1}))")
    "$SYSID" synth "$1" --kinds pump --instron-hz "$2" --seed 7 --pump-speeds "$speeds" \
        --pump-start "$starts" --rig V_t=215,bore1=14.2,bore2=16.8 >/dev/null
}

# --- reading ---------------------------------------------------------------------------
LOG="$WORK/pump_big.csv"
python3 bench/make_log.py "$LOG" "$ROWS"
MB=$(python3 -c "import os,sys; print(f'{os.path.getsize(sys.argv[1])/1e6:.1f}')" "$LOG")
echo "read: $ROWS rows, $MB MB"
"$SYSID" inspect "$LOG" --json >"$WORK/inspect.json"
python3 - "$LOG" "$WORK/inspect.json" <<'EOF'
import json, sys, polars as pl
df = pl.read_csv(sys.argv[1], skip_rows=3, skip_rows_after_header=1)
f = json.load(open(sys.argv[2]))["files"][0]
assert f["rows"] == df.height, (f["rows"], df.height)
firsts = [c["first"] for c in f["channels"]]
want = [float(df[c][0]) for c in df.columns]
assert all(abs(a - b) <= 1e-12 * max(1.0, abs(b)) for a, b in zip(firsts, want)), (firsts, want)
print(f"  check: {f['rows']} rows and first values {firsts} agree with polars; flags: {len(f.get('flags', []))}")
EOF
# sysid and polars take turns, 9 rounds, so that both meet the same load on a shared
# machine (the load of other tenants moves either by half from one minute to the next)
read -r T_READ T_POLARS T_PANDAS < <(python3 - "$LOG" "$SYSID" <<'EOF'
import subprocess, sys, time, polars as pl, pandas as pd
def timed(f):
    t = time.perf_counter(); f(); return time.perf_counter() - t
cmd = [sys.argv[2], "inspect", sys.argv[1], "--json"]
run = lambda: subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
s, p = 1e9, 1e9
for _ in range(9):
    s = min(s, timed(run))
    p = min(p, timed(lambda: pl.read_csv(sys.argv[1], skip_rows=3, skip_rows_after_header=1)))
q = min(timed(lambda: pd.read_csv(sys.argv[1], skiprows=[0, 1, 2, 4])) for _ in range(3))
print(f"{s:.4f} {p:.4f} {q:.4f}")
EOF
)
line "read: sysid inspect --json ($MB MB)" "$T_READ" s "polars.read_csv (in-process)" "$T_POLARS"
line "read: sysid inspect --json ($MB MB)" "$T_READ" s "pandas.read_csv (in-process)" "$T_PANDAS"
python3 -c "import sys; print(f'  sysid reads {float(sys.argv[1]) / float(sys.argv[2]):.0f} MB/s')" "$MB" "$T_READ"
RSS_READ=$(peak_rss_mb "$SYSID" inspect "$LOG" --json)
line "read: sysid inspect peak RSS" "$RSS_READ" MB "parsed columns ($ROWS x 4 x 8 B)" "$(python3 -c "print($ROWS * 32 / 1e6)")"
rm -f "$LOG"

# --- the pump fit ----------------------------------------------------------------------
PUMP="$WORK/pump1"
pump_set "$PUMP" "$PUMP_HZ"
N1=$(rows_of "$PUMP")
echo "fit: $N1 rows in 2 pump logs at $PUMP_HZ Hz"
T_AUTO=$(best_of 3 "$SYSID" fit-pump "$PUMP" --model boyle --out "$WORK/fits")
# sysid's fit and scipy's take turns, 5 rounds (as the reading above)
read -r T_FIT T_SCIPY SCIPY_ROWS SCIPY_REST < <(python3 bench/pump_scipy.py "$PUMP" 5 -- \
    "$SYSID" fit-pump "$PUMP" --model boyle --intervals covariance --out "$WORK/fits")
[ "$SCIPY_ROWS" = "$N1" ] || { echo "pump_scipy.py read $SCIPY_ROWS rows, sysid $N1" >&2; exit 1; }
echo "  scipy: $SCIPY_REST"
"$SYSID" fit-pump "$PUMP" --model boyle --out "$WORK/fits" --json |
    python3 -c 'import json,sys; m=json.load(sys.stdin)["parameters"]; print("  sysid:", " ".join("%s=%.4g" % (k, v["value"]) for k, v in m.items()))'
line "fit: sysid fit-pump --model boyle" "$T_FIT" s "scipy least_squares (in-process)" "$T_SCIPY"
line "fit: sysid fit-pump --model boyle" "$T_FIT" s "target" 0.10
"$SYSID" fit-pump "$PUMP" --model boyle --out "$WORK/fits" --json |
    python3 -c 'import json,sys; print("  by default the intervals are:", json.load(sys.stdin)["interval_method"])'
line "fit: the same with the default --intervals" "$T_AUTO" s "the fit alone" "$T_FIT"
# 4x: four times the sampling rate; 16x: that, with four times the logs (sysid finds no
# strokes in its own segmentation at 16x the rate, where a sample moves 16x less)
for X in 4 16; do
    DIR="$WORK/pump$X"
    pump_set "$DIR" "$((PUMP_HZ * 4))" "$((X / 4))"
    NX=$(rows_of "$DIR")
    TX=$(best_of 1 "$SYSID" fit-pump "$DIR" --model boyle --intervals covariance --out "$WORK/fits")
    python3 -c 'import sys
x, n, t, n1, t1 = sys.argv[1:]
per, per1 = float(t) / int(n), float(t1) / int(n1)
print(f"fit: sysid fit-pump at {x}x rows ({n} rows)".ljust(45), f"{float(t):8.3f} s   | {per * 1e6:.2f} us/row, {per / per1:.2f}x the time per row at 1x")' \
        "$X" "$NX" "$TX" "$N1" "$T_FIT"
    rm -rf "$DIR"
done

# --- diagnose --------------------------------------------------------------------------
PUMP_MODEL=$(ls "$WORK"/fits/pump/v*.json | head -1)
T_DIAG_PUMP=$(best_of 2 "$SYSID" diagnose "$PUMP_MODEL" "$PUMP")
line "diagnose: pump ($N1 rows, 2 logs)" "$T_DIAG_PUMP" s "target" 2.0
TRANS="$WORK/t5"
"$SYSID" synth "$TRANS" --kinds transient --transient-pressures 100,150,200,250,300 \
    --effects line-resonance --seed 3 >/dev/null
"$SYSID" fit-transient "$TRANS" --out "$WORK/fits" >/dev/null
TRANS_MODEL=$(ls "$WORK"/fits/transient/v*.json | head -1)
T_DIAG_TRANS=$(best_of 2 "$SYSID" diagnose "$TRANS_MODEL" "$TRANS")
line "diagnose: transient (5 logs, line resonance)" "$T_DIAG_TRANS" s "target" 1.0

# --- the rig fit (issue 27) --------------------------------------------------------------
# `sysid fit-rig` on a set of all three kinds against fit-pump + fit-actuator +
# fit-transient (--static the actuator's model, as the rig normalises the transient); the
# library's own figure is `cargo bench --bench fit_rig` (docs/PERFORMANCE.md)
RIG="$WORK/rig"
"$SYSID" synth "$RIG" --effects seal-friction --rig V_t=205 --seed 1 >/dev/null
"$SYSID" fit-actuator "$RIG" --effects seal-friction --out "$WORK/fits_a" >/dev/null
ACT_MODEL=$(ls "$WORK"/fits_a/actuator/v*.json | head -1)
T_KINDS=$(python3 -c "print($(best_of 3 "$SYSID" fit-pump "$RIG" --effects seal-friction --intervals covariance --out "$WORK/fits_k") + \
    $(best_of 3 "$SYSID" fit-actuator "$RIG" --effects seal-friction --intervals covariance --out "$WORK/fits_k") + \
    $(best_of 3 "$SYSID" fit-transient "$RIG" --static "$ACT_MODEL" --intervals covariance --out "$WORK/fits_k"))")
T_RIG=$(best_of 3 "$SYSID" fit-rig "$RIG" --effects pump.seal-friction,actuator.seal-friction --intervals covariance --out "$WORK/fits_r")
line "rig: fit-rig, all three kinds" "$T_RIG" s "the kinds' fits, summed" "$T_KINDS"
line "rig: fit-rig, all three kinds" "$T_RIG" s "target: 1.3x the kinds' fits" "$(python3 -c "print(1.3 * $T_KINDS)")"

# --- user effects (issue 25) ----------------------------------------------------------
# A user effect's fit against a catalogue fit with as many effect parameters (3) on the
# same data, without a parent and from one, and `diagnose` with three user effects in
# the effect file against `diagnose` without one (targets: 2x). The set hides Stribeck
# friction; the user effect is its textbook form from v_s = 1 mm/s (tests/one_path.rs),
# beside friction through the modelled P_c and a tank-sensor drift (benches/fit_pump.rs).
UE="$WORK/stribeck"
"$SYSID" synth "$UE" --kinds pump --instron-hz 20 --seed 1 --pump-speeds 2,5,12 \
    --pump-start 0,50,100 --force-term '-(0.4 + 1.2*exp(-(v/4)^2))*sgn(v)' >/dev/null
cp -r "$UE" "$WORK/stribeck0" # the same logs without an effect file
cat >"$UE/effects.toml" <<'TOML'
[effects.stribeck]
kinds = ["pump"]
force = "-(Fc + (Fs - Fc) * exp(-(v / vs)^2)) * sgn(v)"
[effects.stribeck.params]
Fc = { unit = "N", start = 0.5, min = 0.0, max = 20.0 }
Fs = { unit = "N", start = 1.0, min = 0.0, max = 20.0 }
vs = { unit = "mm/s", start = 1.0, min = 0.01, max = 100.0 }

[effects.pressure-friction]
kinds = ["pump"]
force = "-(F0 + k_p * P_c) * sgn(v)"
[effects.pressure-friction.params]
F0 = { unit = "N", start = 0.5, min = 0.0, max = 50.0 }
k_p = { unit = "N/kPa", start = 0.0, min = -1.0, max = 1.0 }

[effects.sensor-drift]
kinds = ["pump"]
pressure = "c_t * t"
[effects.sensor-drift.params]
c_t = { unit = "kPa/s", start = 0.0, min = -1.0, max = 1.0 }
TOML
"$SYSID" fit-pump "$UE" --out "$WORK/fits_u" >/dev/null
BASE_U=$(ls "$WORK"/fits_u/pump/v*.json | head -1)
CAT3=seal-friction,polytropic,load-cell-offset
T_U=$(best_of 3 "$SYSID" fit-pump "$UE" --effects stribeck --intervals covariance --out "$WORK/fits_u1")
T_C=$(best_of 3 "$SYSID" fit-pump "$UE" --effects "$CAT3" --intervals covariance --out "$WORK/fits_u1")
line "user effect: fit-pump --effects stribeck" "$T_U" s "target: 2x --effects $CAT3" "$(python3 -c "print(2 * $T_C)")"
T_U=$(best_of 3 "$SYSID" fit-pump "$UE" --from "$BASE_U" --add stribeck --intervals covariance --out "$WORK/fits_u2")
T_C=$(best_of 3 "$SYSID" fit-pump "$UE" --from "$BASE_U" --add "$CAT3" --intervals covariance --out "$WORK/fits_u2")
line "user effect: the same --from the baseline" "$T_U" s "target: 2x the catalogue's --add" "$(python3 -c "print(2 * $T_C)")"
T_U=$(best_of 2 "$SYSID" diagnose "$BASE_U" "$UE")
T_C=$(best_of 2 "$SYSID" diagnose "$BASE_U" "$WORK/stribeck0")
line "user effect: diagnose, 3 in the effect file" "$T_U" s "target: 2x diagnose without them" "$(python3 -c "print(2 * $T_C)")"

# --- memory ----------------------------------------------------------------------------
BIG="$WORK/pump_mem"
pump_set "$BIG" "$((PUMP_HZ * 5))" 2 # 4 logs at 5x the rate, ~1.6M rows (the issue asks for 1.5M)

NB=$(rows_of "$BIG")
RSS_FIT=$(peak_rss_mb "$SYSID" fit-pump "$BIG" --model boyle --intervals covariance --out "$WORK/fits")
RSS_AUTO=$(peak_rss_mb "$SYSID" fit-pump "$BIG" --model boyle --out "$WORK/fits")
COLS=$(python3 -c "print($NB * 4 * 8 / 1e6)")
line "memory: fit-pump peak RSS ($NB rows)" "$RSS_FIT" MB "parsed columns ($NB x 4 x 8 B)" "$COLS"
line "memory: fit-pump peak RSS ($NB rows)" "$RSS_FIT" MB "target: 4x the parsed columns" "$(python3 -c "print(4 * $COLS)")"
line "memory: the same, default --intervals" "$RSS_AUTO" MB "target: 4x the parsed columns" "$(python3 -c "print(4 * $COLS)")"
echo "load average at the end: $(cut -d' ' -f1-3 /proc/loadavg)"
