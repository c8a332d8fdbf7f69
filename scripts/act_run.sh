#!/usr/bin/env bash
# The ACT dense-versus-sparse run of issue 23 on a 2-core CPU machine, in two resumable steps:
# a 160-episode synthetic dataset (40 per task, 2 s, both cameras at 212 x 120) and the benchmark
# (image and token fusion, 3 seeds, chunk 20, 3000 steps). Run it again to continue after a stop:
# the generator keeps the episodes already written, the benchmark the (variant, seed) runs done.
# Usage: nohup setsid nice -n 19 scripts/act_run.sh [SEEDS...] > runs/act_run.log 2>&1 &
# SEEDS (default 0 1 2) lets two processes share the seeds (one core each); a last call with all
# three seeds skips the finished runs and writes the summary.
# One torch thread: beside other jobs, two OpenMP threads spin on a busy core (x54 slower measured,
# docs/benchmarks.md); alone, one thread gives 3.8 steps/s (image fusion) against 5.8 with two.
set -euo pipefail
cd "$(dirname "$0")/.."
export MUJOCO_GL=egl OMP_NUM_THREADS=1
seeds=("${@:-0 1 2}")
start=$(date +%s)
.venv/bin/contactmimic dataset synth --episodes 40 --out runs/act_data --seconds 2 --width 212 --height 120
echo "synth done after $(( $(date +%s) - start )) s"
# shellcheck disable=SC2068
.venv/bin/contactmimic bench act runs/act_data --out runs/act_run --steps 3000 --eval-every 1000 \
    --seeds ${seeds[@]} --fusions image token --chunk-size 20 --image-size 120 212
echo "bench act (seeds ${seeds[*]}) done after $(( $(date +%s) - start )) s"
