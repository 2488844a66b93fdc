# robot-handover: `make demo` runs one simulated handover (the whole chain), `make test` the tests.
# Both create everything they need on a fresh machine (.venv, pinned packages,
# and, when run as root, the Debian packages for headless rendering and Open3D).

PYTHON ?= python3.11
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
SYSSTAMP := .sysdeps.ok
export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= egl

SYS_PACKAGES := libegl1 libgl1 libegl-mesa0 libgl1-mesa-dri libosmesa6 libusb-1.0-0 libgomp1

.PHONY: demo test bench sysdeps venv clean

$(SYSSTAMP):
	@missing=""; for p in $(SYS_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = "0" ]; then echo "installing system packages:$$missing"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing; \
	  else echo "missing system packages:$$missing (run as root or install them: apt-get install$$missing)"; fi; \
	fi
	@touch $(SYSSTAMP)

sysdeps: $(SYSSTAMP)

$(STAMP): pyproject.toml $(SYSSTAMP)
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "need $(PYTHON)"; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e ".[test,bench,collision,person,distributed]"
	@touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/handover demo --out runs/demo

test: $(STAMP)
	$(PY) -m pytest -q

bench: $(STAMP)
	mkdir -p bench/results
	$(PY) bench/bench_dmp.py --out bench/results/bench_dmp.json
	$(PY) bench/bench_planning.py --repeats 5
	$(PY) bench/bench_perception.py --out bench/results/bench_perception.json
	$(PY) bench/bench_skills.py --repeats 3 --out bench/results/bench_skills.json
	$(PY) bench/bench_first_perception.py --repeats 5 --out bench/results/first_perception.json
	$(VENV)/bin/handover batch --seeds 0-19 --out bench/results/demo-batch
	$(PY) bench/bench_combinations.py --out bench/results/combinations.json
	@command -v chromium >/dev/null 2>&1 || { if [ "$$(id -u)" = "0" ]; then echo "installing chromium (report check)"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium; \
	  else echo "the benchmark report check needs Chromium: apt-get install chromium"; fi; }
	$(PY) -m pip install -q -e ".[distributed]"
	$(PY) bench/profile_episode.py --seed 1 --out bench/results/profile_episode.json
	$(VENV)/bin/handover benchmark run --split all --subset 8 --workers 2 --out runs/benchmark
	$(VENV)/bin/handover benchmark report runs/benchmark --check

clean:
	rm -rf $(VENV) $(SYSSTAMP) runs
