# Two commands: `make demo` runs the main job, `make test` runs the tests. Both install into .venv first.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(VENV)/bin/pip
STAMP := $(VENV)/.installed

.PHONY: install test demo lint bench clean

install: $(STAMP)

$(STAMP): pyproject.toml Makefile
	# offscreen rendering needs EGL (software Mesa); install it when running as root and it is missing
	if [ "$$(id -u)" = 0 ] && ! ldconfig -p | grep -q libEGL_mesa; then \
		apt-get update && apt-get install -y --no-install-recommends libegl1 libegl-mesa0 libgl1; fi
	# the web viewer's browser test drives Debian's Chromium (Playwright's own download cannot run here)
	if [ "$$(id -u)" = 0 ] && ! command -v chromium >/dev/null; then \
		apt-get update && apt-get install -y --no-install-recommends chromium; fi
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PIP) install --upgrade pip
	# torch first, from the CPU wheel: a later dependency asking for torch then installs nothing more.
	$(PIP) install torch==2.13.0
	# the [gpu] and [ray] extras too: their tests (Warp on its CPU device, a local Ray sweep) run here
	$(PIP) install -e '.[dev,gpu,ray]'
	touch $(STAMP)

test: install
	$(VENV)/bin/ruff check src tests
	$(VENV)/bin/lint-imports
	# one pytest worker per core (pytest-xdist), each module on one worker so its fixtures are built once
	OMP_NUM_THREADS=1 $(PY) -m pytest -q -n auto --dist loadscope --durations=15 tests

demo: install
	# DragMesh-2 demo: train PICA and state-only PPO on a drawer and a door, evaluate them with the
	# baselines at damping x1/x2/x4, write runs/demo/report.md (table, plots, a video); about 10 min on 2 cores
	MUJOCO_GL=egl $(VENV)/bin/contactmimic bench dragmesh --preset demo
	# CONTACTMimic demo: the shipped wipe_whiteboard policy with the contact command on and off (16 episodes
	# each from the first frame), their contact table, and one video of both side by side; about 2 min
	MUJOCO_GL=egl $(VENV)/bin/contactmimic eval-contact --method contactmimic=wipe_whiteboard --episodes 16 \
		--conditions original-on original-off --video --table --out runs/demo/humanoid
	# the same policy deployed (1 kHz PD, encoders and IMU; masses, frictions, start noise, 1 ms latency
	# randomized per trial): 10 sim-to-sim trials per command setting; about 1 min
	$(VENV)/bin/contactmimic sim2sim wipe_whiteboard --runs 10 --out runs/demo/sim2sim.json
	@echo "Watch and steer a policy live: $(VENV)/bin/contactmimic play wipe_whiteboard (or pica-door_left), then open http://127.0.0.1:8080"

lint: install
	$(VENV)/bin/ruff check src tests
	$(VENV)/bin/lint-imports
	$(VENV)/bin/ruff format --check src tests

clean:
	rm -rf $(VENV) build *.egg-info src/*.egg-info
