# Two commands on a fresh machine: `make demo` and `make test`. Both build .venv first.
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: install demo docs test lint assets bench results clean

$(STAMP): pyproject.toml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	# The CPU wheel of torch on this machine; a plain `torch` would pull a multi-GB CUDA build.
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e '.[dev]'
	# CommonRoad's reader, without its protobuf==3.20 pin (pyproject.toml says why).
	$(PY) -m pip install -q --no-deps commonroad-io==2026.1
	touch $(STAMP)

install: $(STAMP)

demo: install
	MUJOCO_GL=egl $(PY) -m maya_mj.bridge.demo

docs: install  # the pictures docs/ commits, from the same run as make demo
	MUJOCO_GL=egl $(PY) -m maya_mj.bridge.demo pictures=docs

# Two workers or more (pytest-xdist), each file's tests on one (its fixtures built once): the
# suite's heavy tests are single-threaded, and CI has two cores and 20 minutes.
test: install
	$(PY) -m pytest -q -n auto --maxprocesses=4 --dist loadfile

lint: install
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .

assets: install
	$(PY) -m maya_mj.vehicle.multibody

bench: install
	$(PY) bench/vehicle_physics.py
	$(PY) bench/traffic.py

# The paper's Table 3 at full scale (its plain presets): datasets A-D, every experiment, online prediction in
# the loop, then docs/RESULTS.md.
# About an hour on a 2-core machine; rerunning reuses finished shards. data/A-D become the
# plain presets: a realistic dataset there is replaced (overwrite=true; keep one elsewhere).
EXPERIMENTS := $(basename $(notdir $(wildcard seer/conf/experiment/*.yaml)))
results: install
	for d in A B C D; do $(PY) -m maya_mj.generate dataset=$$d variant=plain overwrite=true || exit 1; done
	for e in $(EXPERIMENTS); do \
		$(PY) -m seer.train +experiment=$$e trainer.enable_progress_bar=false || exit 1; done
	$(PY) -m seer.export ckpt=outputs/train/A_lstm_xy_heading/latest/checkpoints/best.ckpt out=outputs/online/A_lstm.pt
	$(PY) -m maya_mj.bridge.online model=outputs/online/A_lstm.pt episodes=10 out=outputs/online/highway.json
	MUJOCO_GL=egl $(PY) -m maya_mj.bridge.report

clean:
	rm -rf $(VENV) .pytest_cache
	find . -name __pycache__ -prune -exec rm -rf {} +
