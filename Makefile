# hoi-assist-env: set up and run. `make demo` is the main job, `make test` the test suite.
# Both create .venv, install torch (CPU build, torch==2.13.0) first, then the package with its
# dev, ray, docs and rl extras (the test suite runs the benchmark's Ray path on a local cluster,
# trains a few PPO steps with Stable-Baselines3 and builds the documentation site with --strict).

PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp
export MUJOCO_GL ?= egl

.PHONY: setup demo test lint docs benchmarks clean

setup: $(STAMP)

$(STAMP): pyproject.toml
	@ldconfig -p 2>/dev/null | grep -q libEGL_mesa || { \
	  echo "Mesa EGL (software off-screen OpenGL) missing: installing libegl-mesa0 libgl1-mesa-dri"; \
	  (apt-get update -qq && apt-get install -y -qq libegl-mesa0 libgl1-mesa-dri) || \
	  echo "warning: could not install Mesa EGL; off-screen rendering will fail"; }
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet torch==2.13.0
	$(PY) -m pip install --quiet -e ".[dev,ray,docs,rl]"
	@touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/hoi-assist demo --out outputs/demo.mp4

test: $(STAMP)
	$(PY) -m pytest

docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict --site-dir site

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

benchmarks: $(STAMP)
	$(PY) benchmarks/world_speed.py
	$(PY) benchmarks/render_speed.py
	$(PY) benchmarks/env_speed.py

clean:
	rm -rf $(VENV) outputs build site *.egg-info .pytest_cache .ruff_cache
