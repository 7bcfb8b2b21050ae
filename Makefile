# Two commands on a fresh machine: `make demo` and `make test`. Both build .venv first.
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: install demo docs test lint assets bench results real-traffic clean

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

# The "real traffic" section of docs/RESULTS.md: realistic datasets A and C at full size, the
# paper's LSTM on s, d and lane_offset trained three times on each (seeds 0-2) and exported as
# one ensemble, the A trainings fine-tuned on MONA's train split, all scored on both archives
# of ../shared/realdata. About an hour on a 2-core machine (52 min on 2026-12-25); rerunning
# reuses finished shards. REAL_ABOUT is the section's account of how the models were made,
# REAL_NOTES what its shortfalls come from (measured by hand on the models it names: measure
# them again after a retraining).
REAL := outputs/real
REALDATA := ../shared/realdata
REAL_ABOUT := docs/real_traffic_about.md
REAL_NOTES := docs/real_traffic_notes.md
SEEDS := 0 1 2
real-traffic: install
	for d in A C; do $(PY) -m maya_mj.generate dataset=$$d out=data/realistic_$$d progress=false || exit 1; done
	mkdir -p $(REAL)/src/mona $(REAL)/src/ngsim
	tar xzf $(REALDATA)/mona-west-merge.tar.gz -C $(REAL)/src/mona
	tar xzf $(REALDATA)/ngsim-lankershim-peachtree.tar.gz -C $(REAL)/src/ngsim
	for r in mona ngsim; do \
		$(PY) -m maya_mj.dataset import-commonroad $(REAL)/src/$$r out=data/real_$$r overwrite=true || exit 1; done
	for d in A C; do for s in $(SEEDS); do \
		$(PY) -m seer.train +experiment=dataset$${d}_lstm features=xy_lane data.name=realistic_$$d \
			seed=$$s hydra.run.dir=$(REAL)/$${d}_seed$$s trainer.enable_progress_bar=false || exit 1; \
		done; \
		$(PY) -m seer.export out=$(REAL)/$$d.pt \
			ckpt=$$(echo $(foreach s,$(SEEDS),$(REAL)/$${d}_seed$(s)/checkpoints/best.ckpt) | tr ' ' ,) || exit 1; \
	done
	for s in $(SEEDS); do \
		$(PY) -m seer.train +experiment=datasetA_lstm features=xy_lane data.name=real_mona \
			init_from=$(REAL)/A_seed$$s/checkpoints/best.ckpt seed=$$((s + 10)) model.lr=1e-3 \
			trainer.max_epochs=4 hydra.run.dir=$(REAL)/A_mona_seed$$s \
			trainer.enable_progress_bar=false || exit 1; done
	$(PY) -m seer.export out=$(REAL)/A_mona.pt \
		ckpt=$$(echo $(foreach s,$(SEEDS),$(REAL)/A_mona_seed$(s)/checkpoints/best.ckpt) | tr ' ' ,)
	for d in A C; do $(PY) -m seer.drift_response model=$(REAL)/$$d.pt out=docs/real_drift_$$d.png \
		|| exit 1; done
	$(PY) -m seer.real_traffic models=A:$(REAL)/A.pt,C:$(REAL)/C.pt \
		data=MONA:data/real_mona,NGSIM:data/real_ngsim finetuned=MONA:$(REAL)/A_mona.pt \
		about_file=$(REAL_ABOUT) notes_file=$(REAL_NOTES) out=docs

clean:
	rm -rf $(VENV) .pytest_cache
	find . -name __pycache__ -prune -exec rm -rf {} +
