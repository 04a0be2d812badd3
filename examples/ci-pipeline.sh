#!/usr/bin/env bash
# Regenerates the assembly plans of every product in a folder, as a CI job would:
#
#   examples/ci-pipeline.sh PRODUCTS_DIR OUT_DIR
#
# For each PRODUCTS_DIR/NAME.toml it writes OUT_DIR/NAME/seq.json (the best sequence
# of 10 seeded runs, proven optimal by the exact solver where it can be), plan.json and
# plan.txt (the task-level plan) and report.html. The outputs are byte-identical from
# run to run, so a CI job can commit them or diff them against the committed ones.
# It stops at the first stage that fails, with that stage's exit code (1: the product
# or a rule is wrong) after asmplan's message, which names the file and the place.
# ASMPLAN names the binary (default: asmplan on PATH).
set -euo pipefail

asmplan=${ASMPLAN:-asmplan}
usage="usage: ci-pipeline.sh PRODUCTS_DIR OUT_DIR"
products=${1:?$usage}
out=${2:?$usage}

shopt -s nullglob
files=("$products"/*.toml)
if [ ${#files[@]} -eq 0 ]; then
  echo "ci-pipeline: no .toml product files in $products" >&2
  exit 1
fi

stage=""
trap 'echo "ci-pipeline: $stage failed for $product (exit $?)" >&2' ERR

for product in "${files[@]}"; do
  name=$(basename "$product" .toml)
  dir="$out/$name"
  mkdir -p "$dir"
  stage="sequence"
  "$asmplan" --quiet sequence "$product" --runs 10 --seed 1 -o "$dir/seq.json"
  stage="taskplan"
  "$asmplan" taskplan "$dir/seq.json" -o "$dir/plan.json"
  "$asmplan" taskplan "$dir/seq.json" --format text -o "$dir/plan.txt"
  stage="report"
  "$asmplan" --quiet report "$dir"
  echo "$name: $(grep -c '^block' "$dir/plan.txt") blocks, $(wc -l < "$dir/plan.txt") plan lines -> $dir"
done
