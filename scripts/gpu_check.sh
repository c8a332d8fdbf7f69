#!/usr/bin/env bash
# GPU check of the Warp backend, for a machine with a GPU (H100 / H200). Not yet run on a GPU.
#
# The GPU machine this was prepared for has Python 3.12 with torch but no mujoco / warp / rsl_rl, and no network, so
# the wheels travel with the working tree (64 MiB per call; warp-lang's wheel alone is 150 MB):
#   here:   bash scripts/gpu_check.sh --fetch      # py3.12 wheels into .whl/, warp-lang split in parts
#   GPU machine: three calls in a row on the warm machine (it stays warm 30 s after each call):
#             run(carry=[".whl/part1"], command="bash scripts/gpu_check.sh --stage part1")
#             run(carry=[".whl/part2"], command="bash scripts/gpu_check.sh --stage part2")
#             run(carry=[".whl/part3"], command="bash scripts/gpu_check.sh --run", timeout_s=540)
# (about 61 + 61 + 51 MB; av is left out: only video writing needs it)
# --run prints one JSON line per check (and writes them to $OUT/gpu_check.jsonl):
#   bench sim --backend warp --device cuda at 4096 worlds on sit-chair and open-drawer_wide
#   (env steps/s and the ratio to raw mujoco_warp stepping of the same model), then a short
#   sit-chair training on the warp backend (env steps/s from the training log).
# --dry-run runs the same checks here, on Warp's CPU device at 4 worlds with this checkout's .venv,
# with the packages the device lacks (and that are not carried) made unimportable: it checks the
# script and the carried wheel list, not the GPU.
set -uo pipefail
cd "$(dirname "$0")/.."
STAGE=/tmp/cm_wheels
case "${1:-}" in
--fetch)
  rm -rf .whl && mkdir -p .whl/all
  grep -qx '/.whl/' .git/info/exclude 2>/dev/null || echo /.whl/ >> .git/info/exclude
  python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 --implementation cp \
    --platform manylinux_2_28_x86_64 --platform manylinux_2_27_x86_64 --platform manylinux_2_17_x86_64 \
    --platform manylinux2014_x86_64 --platform manylinux1_x86_64 -d .whl/all \
    mujoco==4.0.1 mujoco-core==4.0.1 mujoco-studio==4.0.1 glfw pyopengl mujoco-warp==4.0.0 warp-lang==1.20.1 \
    rsl-rl-lib==5.5.1 tensordict pyvers GitPython gitdb smmap tyro docstring-parser typeguard shtab etils importlib_resources trimesh \
    || exit 1
  mkdir -p .whl/part1 .whl/part2 .whl/part3
  split -b 60M -d -a 1 .whl/all/warp_lang-*.whl .whl/warp.part.
  mv .whl/warp.part.0 .whl/part1/; mv .whl/warp.part.1 .whl/part2/; mv .whl/warp.part.2 .whl/part3/
  find .whl/all -name '*.whl' ! -name 'warp_lang-*' -exec mv {} .whl/part3/ \;
  du -sh .whl/part*; exit 0 ;;
--stage)
  mkdir -p "$STAGE" && cp ".whl/$2"/* "$STAGE"/ && ls -la "$STAGE"; exit 0 ;;
--run|--dry-run) ;;
*) echo "usage: $0 --fetch | --stage partN | --run | --dry-run" >&2; exit 2 ;;
esac

OUTDIR=${OUT:-/tmp/out}; mkdir -p "$OUTDIR"
export PYTHONUNBUFFERED=1 MUJOCO_GL=egl GIT_PYTHON_REFRESH=quiet
if [ "$1" = --run ]; then
  cp .whl/part3/* "$STAGE"/ 2>/dev/null
  cat "$STAGE"/warp.part.* > "$STAGE"/warp_lang-1.20.1-py3-none-manylinux_2_28_x86_64.whl && rm -f "$STAGE"/warp.part.*
  python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target /tmp/site \
    "$STAGE"/*.whl || exit 1
  export PYTHONPATH=/tmp/site:$PWD/src
  PY=python3 DEVICE=cuda WORLDS=4096 STEPS=200 ITERS=10 NSTEPS=24
  nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$OUTDIR/gpu.txt"
else
  BLOCK=$(mktemp -d)
  cat > "$BLOCK/sitecustomize.py" <<'PY'
import importlib.abc
import sys

ABSENT = {"av", "coacd", "daqp", "mink", "qpsolvers", "ray", "jsonschema", "referencing", "rpds"}


class Absent(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ABSENT:
            raise ImportError(f"{name} is not on the device machine and not carried")


sys.meta_path.insert(0, Absent())
PY
  export PYTHONPATH=$BLOCK:$PWD/src
  PY=$PWD/.venv/bin/python DEVICE=cpu WORLDS=4 STEPS=5 ITERS=1 NSTEPS=4
fi
export DEVICE WORLDS
# raw mujoco_warp stepping of each task's model, independent of the env code (CUDA graph on CUDA)
$PY - <<'PY' 2>&1 | tee -a "$OUTDIR/gpu_check.jsonl"
import json, os, time
import torch
from contactmimic.registry import make_env_cfg
from contactmimic.sim import SimCfg
from contactmimic.sim.warp import _buffer_sizes, import_warp, put_model
wp, mjw = import_warp()
device, worlds = os.environ["DEVICE"], int(os.environ["WORLDS"])
wp_device = "cuda:0" if device == "cuda" else "cpu"
for task in ("sit-chair", "open-drawer_wide"):
    cfg = make_env_cfg(task, num_envs=worlds)
    model = cfg.scene().model
    nconmax, njmax = _buffer_sizes(model, 0 if model.nkey else -1,
                                   SimCfg(num_envs=worlds, backend="warp", device=device), wp_device)
    with wp.ScopedDevice(wp_device):
        m, d = put_model(model), mjw.make_data(model, nworld=worlds, nconmax=nconmax, njmax=njmax)
        if model.nkey:
            mjw.reset_data_keyframe(m, d, 0)
        def control_step():
            for _ in range(cfg.sim.decimation):
                mjw.step(m, d)
        if device == "cuda":
            with wp.ScopedCapture() as cap:
                control_step()
            def control_step():
                wp.capture_launch(cap.graph)
        for _ in range(20 if device == "cuda" else 1):
            control_step()
        wp.synchronize()
        steps = 200 if device == "cuda" else 3
        start = time.perf_counter()
        for _ in range(steps):
            control_step()
        wp.synchronize()
    rate = steps * worlds / (time.perf_counter() - start)
    print(json.dumps({"check": f"raw mujoco_warp {task}", "worlds": worlds, "decimation": cfg.sim.decimation,
                      "control_steps_per_s": rate,
                      "gpu": torch.cuda.get_device_name(0) if device == "cuda" else "none (Warp CPU device)"}))
PY
for task in sit-chair open-drawer_wide; do
  timeout 200 $PY -m contactmimic.cli bench sim "$task" --backend warp --device "$DEVICE" --num-envs "$WORLDS" \
    --steps "$STEPS" --rounds 3 --json 2>"$OUTDIR/bench_$task.err" | tee -a "$OUTDIR/gpu_check.jsonl" \
    || { echo "{\"check\": \"bench sim $task\", \"failed\": true}"; tail -5 "$OUTDIR/bench_$task.err"; }
done
# a short humanoid training on the warp backend; env steps/s from its TensorBoard log
start=$(date +%s)
timeout 240 $PY -m contactmimic.cli train sit-chair --method state_only --backend warp --device "$DEVICE" \
  --num-envs "$WORLDS" --num-steps-per-env "$NSTEPS" --iterations "$ITERS" --runs "$OUTDIR/runs" \
  >"$OUTDIR/train.json" 2>"$OUTDIR/train.err" || { echo '{"check": "train", "failed": true}'; tail -5 "$OUTDIR/train.err"; }
WALL=$(( $(date +%s) - start )) $PY - "$OUTDIR/train.json" <<'PY' 2>&1 | tee -a "$OUTDIR/gpu_check.jsonl"
import glob, json, os, sys
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
run_dir = json.loads(open(sys.argv[1]).read().strip().splitlines()[-1])["run_dir"]
events = EventAccumulator(glob.glob(f"{run_dir}/events*")[0])
events.Reload()
fps = [s.value for s in events.Scalars("Perf/total_fps")]
collect = [s.value for s in events.Scalars("Perf/collection_time")]
steady = fps[1:] or fps  # the first iteration includes graph capture and kernel loading
print(json.dumps({"check": "train sit-chair state_only warp", "iterations": len(fps),
                  "total_env_steps_per_s": sum(steady) / len(steady),
                  "collection_s_per_iteration": sum(collect[1:] or collect) / len(collect[1:] or collect),
                  "wall_s": int(os.environ["WALL"])}))
PY
rm -rf "$OUTDIR/runs"
