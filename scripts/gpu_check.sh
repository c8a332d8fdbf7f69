#!/usr/bin/env bash
# GPU check of the Warp backend (issue 10), for a session lent a device machine (H100 / H200).
# Not yet run on a GPU: no session has been lent one since the backend was built.
#
# The device machine has Python 3.12 with torch but no mujoco / warp / rsl_rl, and no network, so
# the wheels travel with the working tree (64 MiB per call; warp-lang's wheel alone is 150 MB):
#   here:   bash scripts/gpu_check.sh --fetch      # py3.12 wheels into .whl/, warp-lang split in parts
#   device: three calls in a row on the warm machine (it stays warm 30 s after each call):
#             run(carry=[".whl/part1"], command="bash scripts/gpu_check.sh --stage part1")
#             run(carry=[".whl/part2"], command="bash scripts/gpu_check.sh --stage part2")
#             run(carry=[".whl/part3"], command="bash scripts/gpu_check.sh --run", timeout_s=540)
# (about 61 + 61 + 51 MB; av is left out: only video writing needs it)
# --run prints one JSON line per check (and writes them to $OUT/gpu_check.jsonl):
#   bench sim --backend warp --device cuda at 4096 worlds on sit-chair and open-drawer_wide
#   (env steps/s and the ratio to raw mujoco_warp stepping of the same model), then a short
#   sit-chair training on the warp backend (env steps/s from the training log).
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
    rsl-rl-lib==5.5.1 tensordict tyro docstring-parser typeguard shtab etils importlib_resources trimesh \
    || exit 1
  mkdir -p .whl/part1 .whl/part2 .whl/part3
  split -b 60M -d -a 1 .whl/all/warp_lang-*.whl .whl/warp.part.
  mv .whl/warp.part.0 .whl/part1/; mv .whl/warp.part.1 .whl/part2/; mv .whl/warp.part.2 .whl/part3/
  find .whl/all -name '*.whl' ! -name 'warp_lang-*' -exec mv {} .whl/part3/ \;
  du -sh .whl/part*; exit 0 ;;
--stage)
  mkdir -p "$STAGE" && cp ".whl/$2"/* "$STAGE"/ && ls -la "$STAGE"; exit 0 ;;
--run) ;;
*) echo "usage: $0 --fetch | --stage partN | --run" >&2; exit 2 ;;
esac

cp .whl/part3/* "$STAGE"/ 2>/dev/null
cat "$STAGE"/warp.part.* > "$STAGE"/warp_lang-1.20.1-py3-none-manylinux_2_28_x86_64.whl && rm -f "$STAGE"/warp.part.*
python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target /tmp/site "$STAGE"/*.whl || exit 1
export PYTHONPATH=/tmp/site:$PWD/src PYTHONUNBUFFERED=1 MUJOCO_GL=egl
OUTDIR=${OUT:-/tmp/out}; mkdir -p "$OUTDIR"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$OUTDIR/gpu.txt"
# raw mujoco_warp stepping of each task's model, independent of the env code (4096 worlds, CUDA graph)
python3 - <<'PY' 2>&1 | tee -a "$OUTDIR/gpu_check.jsonl"
import json, time
import torch
from contactmimic.registry import make_env_cfg
from contactmimic.sim import SimCfg
from contactmimic.sim.warp import _buffer_sizes, import_warp, put_model
wp, mjw = import_warp()
for task in ("sit-chair", "open-drawer_wide"):
    cfg = make_env_cfg(task, num_envs=4096)
    model = cfg.scene().model
    nconmax, njmax = _buffer_sizes(model, 0 if model.nkey else -1, SimCfg(num_envs=4096, backend="warp", device="cuda"), "cuda:0")
    with wp.ScopedDevice("cuda:0"):
        m, d = put_model(model), mjw.make_data(model, nworld=4096, nconmax=nconmax, njmax=njmax)
        if model.nkey:
            mjw.reset_data_keyframe(m, d, 0)
        with wp.ScopedCapture() as cap:
            for _ in range(cfg.sim.decimation):
                mjw.step(m, d)
        for _ in range(20):
            wp.capture_launch(cap.graph)
        wp.synchronize()
        start = time.perf_counter()
        for _ in range(200):
            wp.capture_launch(cap.graph)
        wp.synchronize()
    rate = 200 * 4096 / (time.perf_counter() - start)
    print(json.dumps({"check": f"raw mujoco_warp {task}", "worlds": 4096, "decimation": cfg.sim.decimation,
                      "control_steps_per_s": rate, "gpu": torch.cuda.get_device_name(0)}))
PY
for task in sit-chair open-drawer_wide; do
  timeout 200 python3 -m contactmimic.cli bench sim "$task" --backend warp --device cuda --num-envs 4096 \
    --steps 200 --rounds 3 --json 2>"$OUTDIR/bench_$task.err" | tee -a "$OUTDIR/gpu_check.jsonl" \
    || { echo "{\"check\": \"bench sim $task\", \"failed\": true}"; tail -5 "$OUTDIR/bench_$task.err"; }
done
start=$(date +%s)
timeout 200 python3 -m contactmimic.cli train sit-chair --method state_only --backend warp --device cuda \
  --num-envs 4096 --num-steps-per-env 24 --iterations 10 --runs /tmp/runs 2>"$OUTDIR/train.err" \
  | tee -a "$OUTDIR/gpu_check.jsonl" || { echo '{"check": "train", "failed": true}'; tail -5 "$OUTDIR/train.err"; }
echo "{\"check\": \"train sit-chair 10 it x 4096 x 24\", \"wall_s\": $(( $(date +%s) - start ))}" | tee -a "$OUTDIR/gpu_check.jsonl"
