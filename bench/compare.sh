#!/usr/bin/env bash
# Speed and memory of sysid beside its yardsticks, in one run on this machine
# (docs/PERFORMANCE.md quotes it; CI does not run it).
#
#   bench/compare.sh [ROWS]      # ROWS of the reading log, default 1000000
#
# Reading: `sysid inspect --json` on a ROWS-row Bluehill pump log, as a whole process
# (start-up, reading, flags, JSON out), against polars.read_csv and pandas.read_csv
# in-process on the same file (the interpreter's start-up not counted: the yardstick's
# best case). Each figure is the best of 5 runs. The row count and first values sysid
# reports are checked against polars' before any time is printed.
# Memory: peak RSS of the same `inspect`, from /usr/bin/time -v, beside the size of the
# parsed columns (rows x channels x 8 bytes).
# python3 with polars and pandas comes from pip; the script installs them when missing.
set -euo pipefail
cd "$(dirname "$0")/.."
ROWS="${1:-1000000}"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT

python3 -c 'import polars, pandas' 2>/dev/null \
    || python3 -m pip install --quiet --disable-pip-version-check polars pandas
cargo build --release --locked --quiet
SYSID=target/release/sysid
LOG="$WORK/pump_big.csv"
python3 bench/make_log.py "$LOG" "$ROWS"
MB=$(python3 -c "import os,sys; print(f'{os.path.getsize(sys.argv[1])/1e6:.1f}')" "$LOG")
echo "machine: $(nproc) cores, $(uname -m); log: $ROWS rows, $MB MB"

best_of() { # best wall time in seconds of 5 runs of "$@", output discarded
    python3 - "$@" <<'EOF'
import subprocess, sys, time
best = min(
    (lambda t: (subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL, check=True), time.perf_counter() - t)[1])(time.perf_counter())
    for _ in range(5)
)
print(f"{best:.4f}")
EOF
}

"$SYSID" inspect "$LOG" --json > "$WORK/inspect.json"
python3 - "$LOG" "$WORK/inspect.json" <<'EOF'
import json, sys, polars as pl
df = pl.read_csv(sys.argv[1], skip_rows=3, skip_rows_after_header=1)
f = json.load(open(sys.argv[2]))["files"][0]
assert f["rows"] == df.height, (f["rows"], df.height)
firsts = [c["first"] for c in f["channels"]]
want = [float(df[c][0]) for c in df.columns]
assert all(abs(a - b) <= 1e-12 * max(1.0, abs(b)) for a, b in zip(firsts, want)), (firsts, want)
print(f"check: {f['rows']} rows and first values {firsts} agree with polars; flags: {len(f.get('flags', []))}")
EOF

T_SYSID=$(best_of "$SYSID" inspect "$LOG" --json)
read -r T_POLARS T_PANDAS < <(python3 - "$LOG" <<'EOF'
import sys, time, polars as pl, pandas as pd
def best(f):
    b = 1e9
    for _ in range(5):
        t = time.perf_counter(); f(); b = min(b, time.perf_counter() - t)
    return b
p = best(lambda: pl.read_csv(sys.argv[1], skip_rows=3, skip_rows_after_header=1))
q = best(lambda: pd.read_csv(sys.argv[1], skiprows=[0, 1, 2, 4]))
print(f"{p:.4f} {q:.4f}")
EOF
)
RSS_KB=$(/usr/bin/time -v "$SYSID" inspect "$LOG" --json 2>&1 >/dev/null | awk -F: '/Maximum resident/ {gsub(/ /,"",$2); print $2}')
python3 - "$T_SYSID" "$T_POLARS" "$T_PANDAS" "$MB" "$RSS_KB" "$ROWS" <<'EOF'
import sys
s, p, q, mb, rss, rows = map(float, sys.argv[1:])
print(f"read  sysid inspect (whole process) {s:.3f} s  {mb/s:6.0f} MB/s")
print(f"read  polars.read_csv (in-process)  {p:.3f} s  {mb/p:6.0f} MB/s   sysid = {p/s:.2f}x polars")
print(f"read  pandas.read_csv (in-process)  {q:.3f} s  {mb/q:6.0f} MB/s   sysid = {q/s:.2f}x pandas")
cols = rows * 4 * 8 / 1e6
print(f"mem   sysid inspect peak RSS {rss/1e3:.0f} MB; parsed columns {cols:.0f} MB; file {mb:.0f} MB")
EOF
