#!/bin/bash
cd /work/main
for spec in lean_on_backrest_1:backrest lean_on_backrest_2:backrest sit_in_front_of_table:table/top; do
  m=${spec%%:*}; part=${spec#*:}
  for start in still kicked; do
    out=docs/results/part_off/${m}_${start}
    [ -f $out/results.json ] && continue
    OMP_NUM_THREADS=1 nice .venv/bin/contactmimic eval-contact --method contactmimic=$m \
      --conditions original-on original-off:$part --start $start --episodes 16 --out $out --table
  done
done
