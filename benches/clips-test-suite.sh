#!/usr/bin/env bash
# Runs the test files of CLIPS 6.30's own regression suite (the test_suite
# folder of its sources, for example a clone of github.com/smarr/CLIPS; not
# part of asmplan) through CLIPS 6.30 (`clips -f2`) and `asmplan rules`, and
# reports which print the same bytes.
#
#   cargo build --release && benches/clips-test-suite.sh FOLDER [PATTERN]
#
# FOLDER holds the suite's NAME.tst files, each of which batches NAME.bat.
# Each NAME.bat runs as its .tst runs it, after (unwatch all), (clear) and
# (set-strategy depth), but as the batch file given to `clips -f2` (so
# without the echo of each command), with its output on standard output
# instead of a dribble file, in a copy of FOLDER (asmplan with --out-dir there,
# so both write their files in the same place); PATTERN (a shell glob, default '*')
# picks tests by name. A test that uses COOL (defclass, instances, message
# handlers), which asmplan does not have, is counted apart. Prints one line
# per test (same, DIFFERS, COOL, or TIMEOUT) and the counts; each run gets 60 s.
set -euo pipefail
folder=$(cd "${1:?usage: clips-test-suite.sh FOLDER [PATTERN]}" && pwd)
pattern=${2:-*}
root=$(cd "$(dirname "$0")/.." && pwd)
asmplan=${ASMPLAN:-$root/target/release/asmplan}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cp -r "$folder"/. "$work"
cd "$work"
mkdir -p Actual Results
cool='defclass|make-instance|definstances|defmessage-handler|\(send |\(object |instancep|do-for-instance|do-for-all-instances|find-instance|find-all-instances'
same=0 differs=0 uses_cool=0 timeouts=0
for tst in *.tst; do
  name=${tst%.tst}
  # shellcheck disable=SC2254
  case $name in $pattern) ;; *) continue ;; esac
  [ -f "$name.bat" ] || continue
  # The files the test reads: its .bat, and what that loads.
  files=("$name.bat")
  while IFS= read -r f; do [ -f "$f" ] && files+=("$f"); done < <(
    grep -oE '\((load|load\*|batch|batch\*|load-facts) +"?[^ ")]+' "$name.bat" |
      sed -E 's/^\((load|load\*|batch|batch\*|load-facts) +"?//' | sort -u)
  if grep -qE "$cool" "${files[@]}"; then
    printf '%-12s COOL\n' "$name"; uses_cool=$((uses_cool + 1)); continue
  fi
  { printf '(unwatch all)\n(clear)\n(set-strategy depth)\n'; cat "$name.bat"; printf '\n(exit)\n'; } > "run-$name.bat"
  status=same
  timeout 60 clips -f2 "run-$name.bat" < /dev/null > "$name.clips" 2>&1 || status=TIMEOUT
  timeout 60 "$asmplan" rules --out-dir . "run-$name.bat" < /dev/null > "$name.ours" 2> "$name.err" || {
    [ $? -eq 124 ] && status=TIMEOUT
  }
  if [ "$status" = same ] && ! cmp -s "$name.clips" "$name.ours"; then status=DIFFERS; fi
  case $status in
    same) same=$((same + 1)) ;;
    DIFFERS) differs=$((differs + 1)) ;;
    TIMEOUT) timeouts=$((timeouts + 1)) ;;
  esac
  printf '%-12s %s\n' "$name" "$status"
done
printf 'same %d, differs %d, timeout %d, COOL %d\n' "$same" "$differs" "$timeouts" "$uses_cool"
