# roadside: make setup | test | reproduce | lab
# Everything runs from a fresh clone: `make test` and `make reproduce` call `make setup` first.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.setup-stamp
PROFILE ?= cpu
export PYOPENGL_PLATFORM := egl
export YOLO_OFFLINE := 1
export YOLO_CONFIG_DIR := $(CURDIR)/build/ultralytics
export MPLBACKEND := Agg

.PHONY: setup system test unit notebooks-smoke reproduce lab lock clean

setup: system $(STAMP)

system:
	@./scripts/setup_system.sh

# Re-run only when the pinned dependency set or the package metadata changed.
$(STAMP): requirements.lock pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip==26.3 setuptools==84.2.1 wheel==0.48.0
	$(PY) -m pip install -q -r requirements.lock
	$(PY) -m pip install -q --no-deps --no-build-isolation -e .
	$(PY) -m ipykernel install --sys-prefix --name python3 --display-name "Python 3 (roadside)" >/dev/null
	@touch $(STAMP)

test: setup
	$(PY) -m pytest -q
	$(PY) -m roadside notebooks --profile smoke --out build/notebooks-smoke

unit: setup
	$(PY) -m pytest -q

reproduce: setup
	$(PY) -m roadside train --profile $(PROFILE)
	$(PY) -m roadside notebooks --profile $(PROFILE) --out results/notebooks --results results

lab: setup
	$(VENV)/bin/jupyter lab notebooks

lock: setup
	{ echo "# Full pinned environment (pip freeze of a working setup). make setup installs exactly this."; \
	  echo "# Regenerate with: make lock"; \
	  $(PY) -m pip freeze --exclude-editable | grep -v '^roadside'; } > requirements.lock

clean:
	rm -rf build
