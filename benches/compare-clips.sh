#!/usr/bin/env bash
# Whole-process timings of CLIPS 6.30 (`clips -f2`) and `asmplan rules` on the
# Debian example programs and the task-plan workload, interleaved in one run
# so that both see the same machine. Prints program, CLIPS s, asmplan s and
# the ratio (asmplan / CLIPS), each the median of ROUNDS runs (default 5;
# the workloads run once, as CLIPS takes about six minutes at N = 10000).
#
#   cargo build --release --examples && benches/compare-clips.sh [--with FOLDER] [ROUNDS] [PATTERN]
#
# PATTERN (a shell glob, default '*') picks programs by name, for example
# 'sudoku-*' or '[!w]*' (all but the workloads).
# --with FOLDER adds the classic benchmarks found anywhere under FOLDER, which
# holds copies of other people's repositories (not part of asmplan): the
# manners*.bat and waltz*.bat of smarr/CLIPS's examples, each run unchanged
# in its own folder (with an (exit) after it, where CLIPS would otherwise
# wait at its prompt), and river.clp and constant-*.clp of noxdafox/clips's
# examples/benchmarks, each loaded, reset and run.
# With PEER=path/to/another/asmplan, that binary runs in CLIPS's place, so two
# builds are timed against each other (a change that must keep the speed);
# the outputs must then be the same bytes too.
# Needs Debian's clips and clips-common. Outputs are also compared byte for
# byte; a difference is reported and fails the script.
set -euo pipefail
with=""
if [ "${1:-}" = --with ]; then
  with=$(cd "${2:?--with needs a folder}" && pwd)
  shift 2
fi
rounds=${1:-5}
pattern=${2:-*}
root=$(cd "$(dirname "$0")/.." && pwd)
asmplan=${ASMPLAN:-$root/target/release/asmplan}
peer=${PEER:-}
workload=$root/target/release/examples/workload
examples=/usr/share/doc/clips-common/examples
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cp -r "$examples"/. "$work"
find "$work" -name '*.gz' -exec gzip -df {} +
cd "$work"

batch() { # name, then the batch text (its last newline, which CLIPS needs
           # to run the final (exit), is restored here)
  printf '%b\n' "$2" > "$1.bat"
}
lrr() { printf '(load "%s")\n(reset)\n(run)\n(exit)\n' "$1"; }
sudoku() {
  printf '(load "sudoku/sudoku.clp")\n(load "sudoku/solve.clp")\n(load "sudoku/output-simple.clp")\n(load "sudoku/puzzles/%s.clp")\n(reset)\n(run)\n(exit)\n' "$1"
}
programs=()
add() { programs+=("$1"); batch "$1" "$2"; printf '%b' "${3:-}" > "$1.in"; }
add zebra "$(lrr zebra.clp)"
add wordgame "$(lrr wordgame.clp)"
add mab "$(lrr mab.clp)"
add auto "$(lrr auto.clp)" 'no\nyes\nno\nyes\nno\nno\nno\nyes\n'
add stove "$(lrr stove.clp)" '1\ny\nn\ny\nn\ny\nn\ny\nn\ny\nn\n'
add dilemma1 "$(lrr dilemma1.clp)"
add cam "$(lrr cam.clp)"
add wine "$(lrr wine.clp)" 'medium\nred\nfull\nstrong\nyes\nspicy\nmeat\n'
add animal "$(lrr animal.clp)" 'yes\nyes\nno\nyes\nno\n'
add usedcar "$(lrr usedcar.clp)" "$(printf '1\\n%.0s' $(seq 200))"
add ttt "$(lrr ttt.clp)" '1\n1\n2\n2\n3\n1\n1\n3\n2\n1\n3\n3\n1\n2\n2\n3\nno\n'
add nematode "$(lrr nematode.clp)" "yes\nyes\npresent\n$(printf 'yes\\n%.0s' $(seq 40))"
add rx7 "$(lrr rx7.clp)" "1\n$(printf 'no\\n%.0s' $(seq 30))7\n"
add sudoku-grid3x3-p1 "$(sudoku grid3x3-p1)"
add sudoku-grid3x3-p18 "$(sudoku grid3x3-p18)"
add sudoku-grid4x4-p17 "$(sudoku grid4x4-p17)"
for n in 1000 10000; do
  "$workload" "$n" > "workload-$n.bat"; : > "workload-$n.in"; programs+=("workload-$n")
done

# Programs from --with: each runs in a copy of its own folder.
declare -A dir_of=()
if [ -n "$with" ]; then
  while IFS= read -r f; do
    name=$(basename "$f" .bat); home="ext-$(basename "$(dirname "$f")")"
    [ -d "$home" ] || cp -r "$(dirname "$f")" "$home"
    { cat "$f"; printf '\n(exit)\n'; } > "$home/$name-run.bat"
    programs+=("$name"); dir_of[$name]="$home"; : > "$home/$name-run.in"
  done < <(find "$with" \( -name 'manners*.bat' -o -name 'waltz*.bat' \) | sort -V)
  while IFS= read -r f; do
    name=$(basename "$f" .clp); home="ext-$(basename "$(dirname "$f")")"
    [ -d "$home" ] || cp -r "$(dirname "$f")" "$home"
    lrr "$name.clp" > "$home/$name-run.bat"
    programs+=("$name"); dir_of[$name]="$home"; : > "$home/$name-run.in"
  done < <(find "$with" \( -name river.clp -o -name 'constant-[cpt]-*.clp' \) | sort -V)
fi

now() { date +%s.%N; }
median() { printf '%s\n' "$@" | sort -n | awk '{v[NR]=$1} END {print v[int((NR+1)/2)]}'; }
status=0
label="CLIPS s"; [ -n "$peer" ] && label="peer s"
printf '%-22s %10s %10s %7s\n' program "$label" "asmplan s" ratio
for p in "${programs[@]}"; do
  # shellcheck disable=SC2254
  case $p in $pattern) ;; *) continue ;; esac
  c=(); a=()
  n=$rounds
  case $p in workload-*) n=1 ;; esac # CLIPS needs minutes at N = 10000
  home=${dir_of[$p]:-.}; b=$p; [ "$home" = . ] || b=$p-run
  for _ in $(seq "$n"); do
    s=$(now)
    if [ -n "$peer" ]; then (cd "$home" && "$peer" rules "$b.bat" < "$b.in" > "$b.clips")
    else (cd "$home" && clips -f2 "$b.bat" < "$b.in" > "$b.clips"); fi
    e=$(now); c+=("$(echo "$e - $s" | bc)")
    s=$(now); (cd "$home" && "$asmplan" rules "$b.bat" < "$b.in" > "$b.ours"); e=$(now)
    a+=("$(echo "$e - $s" | bc)")
  done
  cm=$(median "${c[@]}"); am=$(median "${a[@]}")
  same=""; cmp -s "$home/$b.clips" "$home/$b.ours" || { same="  OUTPUT DIFFERS"; status=1; }
  printf '%-22s %10.3f %10.3f %7.2f%s\n' "$p" "$cm" "$am" "$(echo "$am / $cm" | bc -l)" "$same"
done
exit $status
