#!/usr/bin/env bash
# The benchmark matrix of the solver step: the UCS case (cases/ucs.toml) unloaded (from
# rest) and fractured past the peak (the state at the run's post-peak stop), on 1 and 2
# threads; prints one Markdown table (triangle-steps per second, the 2-thread speed-up,
# the share of each stage of the step, memory per triangle) and writes it with the raw
# JSON of every cell to target/bench/.
#
#   scripts/bench.sh [--element-size H] [--steps N] [--threads "1 2"]
#
# H defaults to the seed's 1 mm. The fractured state is made once by running the case to
# its post-peak stop (`fdem run --save-state`; about 15 minutes at 1 mm on 2 cores) and
# cached in target/bench/; it is made again when it is missing or no longer loads.
# Timings need a quiet machine: run nothing else meanwhile.
set -euo pipefail
# shellcheck source=scripts/common.sh
. "$(dirname "${BASH_SOURCE[0]}")/common.sh"

H=1e-3
STEPS=2000
THREADS="1 2"
while [ $# -gt 0 ]; do
    case "$1" in
    --element-size) H="$2"; shift 2 ;;
    --steps) STEPS="$2"; shift 2 ;;
    --threads) THREADS="$2"; shift 2 ;;
    -h | --help) sed -n '2,13p' "$0"; exit 0 ;;
    *) echo "bench.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
    esac
done

ensure_all
"${CARGO_BUILD[@]}"
FDEM=target/release/fdem
CASE=cases/ucs.toml
CACHE=target/bench
mkdir -p "$CACHE"
STATE="$CACHE/ucs_h${H}_postpeak.state"

if [ ! -s "$STATE" ] || ! "$FDEM" bench "$CASE" --element-size "$H" --state "$STATE" \
    --steps 1 --warmup 0 --threads 1 --json >/dev/null 2>&1; then
    echo "== making the fractured state: $CASE at h = $H m to its post-peak stop"
    "$FDEM" run "$CASE" --element-size "$H" --out "$CACHE/ucs_h${H}_run" --quiet --no-netcdf \
        --save-state "$STATE.partial"
    mv "$STATE.partial" "$STATE"
fi

for t in $THREADS; do
    echo "== unloaded, $t thread(s)"
    "$FDEM" bench "$CASE" --element-size "$H" --steps "$STEPS" --threads "$t" --json \
        >"$CACHE/unloaded_t$t.json"
    echo "== fractured past the peak, $t thread(s)"
    "$FDEM" bench "$CASE" --element-size "$H" --state "$STATE" --steps "$STEPS" --threads "$t" \
        --json >"$CACHE/fractured_t$t.json"
done

"$VENV/bin/python" - "$CACHE" "$H" "$STEPS" $THREADS <<'EOF'
import json, pathlib, platform, subprocess, sys
cache, h, steps, threads = pathlib.Path(sys.argv[1]), sys.argv[2], sys.argv[3], sys.argv[4:]
stages = ["joints", "contact_detection", "contact_forces", "platens",
          "triangles_integrate", "fracture"]
commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                        text=True).stdout.strip() or "?"
cpu = "?"
try:
    for line in open("/proc/cpuinfo"):
        if line.startswith("model name"):
            cpu = line.split(":", 1)[1].strip()
            break
except OSError:
    pass
lines = [
    f"`scripts/bench.sh` at {commit}: {cpu}, h = {h} m, {steps} timed steps per cell",
    "",
    "| state | threads | M triangle-steps/s | speed-up | "
    + " | ".join(stages) + " | bytes/triangle |",
    "|---|---|---|---|" + "---|" * len(stages) + "---|",
]
for state in ["unloaded", "fractured"]:
    base = None
    for t in threads:
        d = json.loads((cache / f"{state}_t{t}.json").read_text())
        rate = d["triangle_steps_per_second"]
        base = base or rate
        per_step = sum(d["stages"].values()) or 1.0
        shares = " | ".join(f"{100 * d['stages'].get(s, 0.0) / per_step:.1f} %" for s in stages)
        lines.append(
            f"| {state} | {d['threads']} | {rate / 1e6:.2f} | {rate / base:.2f} | {shares} | "
            f"{d['memory_per_triangle_bytes']:.0f} |")
d = json.loads((cache / f"unloaded_t{threads[0]}.json").read_text())
lines += ["", f"{d['triangles']} triangles, {d['joints']} joints, dt = {d['dt_s']:.4e} s"]
table = "\n".join(lines)
(cache / "table.md").write_text(table + "\n")
print(table)
EOF
