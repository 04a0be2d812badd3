#!/usr/bin/env bash
# `asmplan locate` against the same coarse-to-fine method written with OpenCV
# (benches/opencv_locate.py), interleaved in one run on the same generated
# 1296 x 966 scenes (eight templates of 60-120 px, all rotations): per scene
# asmplan's wall and CPU seconds (2 threads, whole process), OpenCV's CPU
# seconds (masked and unmasked), and the parts each finds. Medians over the scenes.
#
#   cargo build --release --examples && benches/compare-opencv.sh [SEEDS...]
#
# Needs python3 with opencv-python-headless and numpy.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
asmplan=${ASMPLAN:-$root/target/release/asmplan}
make_scene=$root/target/release/examples/make_scene
seeds=("$@")
[ ${#seeds[@]} -gt 0 ] || seeds=(1 2 3 4 5)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
printf 'seed\tasmplan wall s\tasmplan cpu s\tfound\topencv cpu s\tfound\topencv no-mask cpu s\tfound\n'
for s in "${seeds[@]}"; do
  d=$work/s$s
  "$make_scene" "$d" "$s" > /dev/null
  /usr/bin/time -f '%e %U %S' -o "$work/time" "$asmplan" locate "$d/scene.png" \
    --templates "$d/templates" --threads 2 -o "$d/parts.json" 2> /dev/null || true
  read -r wall user sys < <(tail -n 1 "$work/time")
  found=$(python3 - "$d" <<'PY'
import json, math, sys
d = sys.argv[1]
truth = {t["name"]: t for t in json.load(open(f"{d}/truth.json"))}
parts = json.load(open(f"{d}/parts.json"))["parts"]
ok = sum(1 for p in parts if truth[p["name"]]["present"] and p["found"] and
         math.hypot(p["matches"][0]["x"] - truth[p["name"]]["x"], p["matches"][0]["y"] - truth[p["name"]]["y"]) < 3)
print(f"{ok}/{sum(t['present'] for t in truth.values())}")
PY
)
  cv=$(python3 "$root/benches/opencv_locate.py" "$d" | cut -f2,3)
  cvn=$(python3 "$root/benches/opencv_locate.py" --no-mask "$d" | cut -f2,3)
  printf '%s\t%s\t%.2f\t%s\t%s\t%s\n' "$s" "$wall" "$(echo "$user + $sys" | bc)" "$found" "$cv" "$cvn"
done | tee "$work/rows"
python3 - "$work/rows" <<'PY'
import statistics, sys
rows = [l.split("\t") for l in open(sys.argv[1]) if l.strip()]
med = lambda i: statistics.median(float(r[i]) for r in rows)
wall, cpu, cv, cvn = med(1), med(2), med(4), med(6)
print(f"median\t{wall:.2f}\t{cpu:.2f}\t\t{cv:.2f}\t\t{cvn:.2f}")
print(f"asmplan CPU / OpenCV CPU: {cpu / cv:.2f} (masked), {cpu / cvn:.2f} (no mask)")
PY
