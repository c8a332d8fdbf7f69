#!/usr/bin/env bash
# The ACT dense-versus-sparse run of issue 23 on a 2-core CPU machine, in two resumable steps:
# a 160-episode synthetic dataset (40 per task, 2 s, both cameras at 212 x 120) and the benchmark
# (image and token fusion, 3 seeds, chunk 20, 3000 steps). Run it again to continue after a stop:
# the generator keeps the episodes already written, the benchmark the (variant, seed) runs done.
# Usage: nohup setsid nice -n 19 scripts/act_run.sh > runs/act_run.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/.."
export MUJOCO_GL=egl
start=$(date +%s)
.venv/bin/contactmimic dataset synth --episodes 40 --out runs/act_data --seconds 2 --width 212 --height 120
echo "synth done after $(( $(date +%s) - start )) s"
.venv/bin/contactmimic bench act runs/act_data --out runs/act_run --steps 3000 --eval-every 1000 \
    --seeds 0 1 2 --fusions image token --chunk-size 20 --image-size 120 212
echo "bench act done after $(( $(date +%s) - start )) s"
