#!/usr/bin/env bash
# locate's accuracy on full-size generated scenes (1296 × 966, eight parts, two absent):
# per seed the worst position, angle and scale error of the present parts, the parts
# missed or falsely found, the lowest score of a found part and the highest best score
# of an absent one; then the totals.
#
#   cargo build --release --examples && benches/locate-accuracy.sh [FIRST LAST [HARD...]]
#
# Defaults: seeds 1–30, hard (blur, strong noise, ±20 % brightness) 5 6 13–16 24–30.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
asmplan=${ASMPLAN:-$root/target/release/asmplan}
make_scene=$root/target/release/examples/make_scene
first=${1:-1}
last=${2:-30}
shift 2 2>/dev/null || true
hard=" ${*:-5 6 13 14 15 16 24 25 26 27 28 29 30} "
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for seed in $(seq "$first" "$last"); do
  flag=""
  case $hard in *" $seed "*) flag=--hard ;; esac
  "$make_scene" "$work/s$seed" "$seed" $flag > /dev/null
  "$asmplan" -q locate "$work/s$seed/scene.png" --templates "$work/s$seed/templates" \
    -o "$work/s$seed/parts.json" 2>/dev/null || true
done
python3 - "$work" "$first" "$last" <<'PY'
import json, math, sys
work, first, last = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
tot = dict(pos=0.0, ang=0.0, scale=0.0, present=1e9, absent=-1e9, found=0, parts=0, bad=[])
for s in range(first, last + 1):
    truth = {t['name']: t for t in json.load(open(f'{work}/s{s}/truth.json'))}
    parts = json.load(open(f'{work}/s{s}/parts.json'))['parts']
    w = [0.0, 0.0, 0.0]; bad = []; lo = 1e9; hi = -1e9
    for p in parts:
        t = truth[p['name']]
        if not t['present']:
            hi = max(hi, p['best_score'])
            if p['found']: bad.append(('false positive', p['name'], round(p['best_score'])))
            continue
        tot['parts'] += 1
        if not p['found']:
            bad.append(('missed', p['name'], round(p['best_score']))); continue
        tot['found'] += 1
        m = p['matches'][0]; lo = min(lo, m['score'])
        w = [max(w[0], math.hypot(m['x'] - t['x'], m['y'] - t['y'])),
             max(w[1], abs((m['angle_deg'] - t['angle_deg'] + 540) % 360 - 180)),
             max(w[2], abs(m['scale'] / t['scale'] - 1))]
    print(f'seed {s:2}: worst {w[0]:.2f} px, {w[1]:.2f}°, {100*w[2]:.1f} %; lowest found {lo:.0f}, highest absent {hi:.0f} {bad if bad else ""}')
    tot['pos'] = max(tot['pos'], w[0]); tot['ang'] = max(tot['ang'], w[1]); tot['scale'] = max(tot['scale'], w[2])
    tot['present'] = min(tot['present'], lo); tot['absent'] = max(tot['absent'], hi)
    tot['bad'] += [(s,) + b for b in bad]
print(f"found {tot['found']} of {tot['parts']} present parts; worst {tot['pos']:.2f} px, {tot['ang']:.2f}°, {100*tot['scale']:.1f} %; "
      f"lowest found {tot['present']:.0f}, highest absent {tot['absent']:.0f}; {tot['bad']}")
PY
