#!/usr/bin/env bash
# Regenerates every picture the README shows into docs/, as listed in
# docs/figures.txt: the demo (20 runs, `demo --runs 20`), the three comparisons whose commands
# the README gives, the imitated swing's rollout, and screenshots of the
# replay pages in headless Chromium (scripts/browser-check.sh, which also
# checks them). Pictures in docs/ that the list no longer names are removed.
# Run it after any change that moves the results (about 3 minutes on a
# 2-core machine once built).
#
# Usage: scripts/readme-figures.sh
set -euo pipefail
cd "$(dirname "$0")/.."

OUT=target/readme-figures
LIST=docs/figures.txt
step() { printf '\n==> %s\n' "$*"; }

step "release build"
cargo build --release --quiet -p host-trainer
HT=target/release/host-trainer
rm -rf "$OUT"
mkdir -p "$OUT"

# Each source of docs/figures.txt, named as in its second column.
step "demo (20 runs of each task on the realistic plant, the swing-up)"
"$HT" demo --runs 20 -o "$OUT/demo" | tail -n 1
LEARNERS=power,enac,vpg,fdg,rwr
for spec in reach:1000 via-point:1000 swing-up:300; do
  task=${spec%%:*} rollouts=${spec#*:}
  step "compare on $task"
  "$HT" compare --task "$task" --algos "$LEARNERS" --runs 20 --rollouts "$rollouts" --seed 1 \
    -o "$OUT/compare-$task"
done
step "the imitated swing's rollout"
mkdir -p "$OUT/rollout-imitated"
"$HT" rollout --task ball-in-cup --policy "$OUT/demo/ball-in-cup/imitated.json" \
  -o "$OUT/rollout-imitated/rollout.csv" --plot "$OUT/rollout-imitated/ball-in-cup-imitated.png"
step "the replay pages in Chromium (checked, and their screenshots)"
./scripts/browser-check.sh "$OUT/demo" "$OUT/browser"

step "copying into docs/"
listed=()
while read -r name source file; do
  case "$name" in ''|'#'*) continue ;; esac
  test -s "$OUT/$source/$file" || { echo "missing $OUT/$source/$file (for docs/$name)" >&2; exit 1; }
  cp "$OUT/$source/$file" "docs/$name"
  listed+=("$name")
  echo "docs/$name <- $source/$file"
done < "$LIST"
for picture in docs/*.png; do
  name=$(basename "$picture")
  if ! printf '%s\n' "${listed[@]}" | grep -qx "$name"; then
    echo "removing docs/$name (no longer in $LIST)"
    rm "$picture"
  fi
done
