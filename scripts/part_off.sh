#!/usr/bin/env bash
# The one-part "off" readings of docs/results/part_off/: each shipped seated policy with the command
# on and with one part's contacts off (the backrest, or the table), from both starts, 16 episodes.
# Resumable: a folder that already holds its results.json is skipped.
set -euo pipefail
cd "$(dirname "$0")/.."
for spec in lean_on_backrest_1:backrest lean_on_backrest_2:backrest sit_in_front_of_table:table/top; do
  m=${spec%%:*}; part=${spec#*:}
  for start in still kicked; do
    out=docs/results/part_off/${m}_${start}
    [ -f "$out/results.json" ] && continue
    OMP_NUM_THREADS=1 nice .venv/bin/contactmimic eval-contact --method "contactmimic=$m" \
      --conditions original-on "original-off:$part" --start "$start" --episodes 16 --out "$out" --table
  done
done
