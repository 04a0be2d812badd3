#!/usr/bin/env bash
# The exact solver on generated products: per seed the wall time (the SGA warm start
# included), the states created, whether it proved the optimum, and the gap between
# the best known FF and the bound when it did not.
#
#   cargo build --release --examples && benches/exact-scale.sh [N [FIRST LAST [LIMIT]]]
#
# Defaults: N = 50, seeds 1–10, --exact-limit 20000000 (the default, within 4 GB).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
asmplan=${ASMPLAN:-$root/target/release/asmplan}
genproduct=$root/target/release/examples/genproduct
n=${1:-50}
first=${2:-1}
last=${3:-10}
limit=${4:-20000000}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
printf '%-5s %-9s %-6s %-10s %-10s %-9s %s\n' n seed proven states seconds "peak MB" "best / bound"
for seed in $(seq "$first" "$last"); do
  "$genproduct" "$n" "$seed" > "$work/p.toml"
  start=$(date +%s.%N)
  /usr/bin/time -f %M -o "$work/mem" "$asmplan" -q sequence "$work/p.toml" \
    --algorithm exact --exact-limit "$limit" -o "$work/seq.json"
  end=$(date +%s.%N)
  python3 - "$work/seq.json" "$n" "$seed" "$start" "$end" "$(cat "$work/mem")" <<'PY'
import json, sys
doc = json.load(open(sys.argv[1]))
o = doc["optimum"]
n, seed, start, end, kb = sys.argv[2], sys.argv[3], float(sys.argv[4]), float(sys.argv[5]), int(sys.argv[6])
gap = "" if o["proven"] else f'{o["fitness"]:.6f} / {o["bound"]:.6f}'
print(f'{n:<5} {seed:<9} {str(o["proven"]).lower():<6} {o["states"]:<10} {end - start:<10.2f} {kb / 1024:<9.0f} {gap}')
PY
done
