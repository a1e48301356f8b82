# One-command set-up. `make demo` installs everything (system libraries, a
# virtual environment with the CPU build of torch) and runs the main job;
# `make test` installs and runs the lint and the test suite.
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install system-deps demo test test-all lint bench clean

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q torch==2.13.0
	$(BIN)/pip install -q -e '.[test]'
	touch $(STAMP)

install: system-deps $(STAMP)

system-deps:
	@bash .ci/system-deps

demo: install
	MUJOCO_GL=egl $(BIN)/decision-nav demo

lint: install
	$(BIN)/ruff check .

test: install lint
	MUJOCO_GL=egl $(BIN)/pytest

test-all: install
	MUJOCO_GL=egl $(BIN)/pytest -m ''

# Every layer's benchmark; outputs committed under results/bench/ (run on an idle machine).
bench: install
	MUJOCO_GL=egl $(BIN)/decision-nav bench planner --out results/bench
	MUJOCO_GL=egl $(BIN)/decision-nav bench sim --out results/bench
	MUJOCO_GL=egl $(BIN)/decision-nav bench maps --out results/bench
	MUJOCO_GL=egl $(BIN)/decision-nav bench controller --out results/bench/controller.json
	MUJOCO_GL=egl $(BIN)/decision-nav bench localization --kidnaps 100 --out results/bench/localization.json
	MUJOCO_GL=egl $(BIN)/decision-nav bench supervisor --out results/bench/supervisor.json
	MUJOCO_GL=egl $(BIN)/decision-nav bench stack --out results/bench
	$(BIN)/decision-nav bench cli --out results/bench
	MUJOCO_GL=egl $(BIN)/decision-nav bench console --stops 10 --out results/bench/console.json

clean:
	rm -rf $(VENV) build *.egg-info
