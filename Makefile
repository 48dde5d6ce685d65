# siad-sim: make setup | make run | make test | make test-fast | make lint  [PYTEST_ARGS="-k foo"]
SHELL := /bin/bash
PYTEST_ARGS ?=
RUN_ARGS ?=
PKG := src/siad_sim_nodes
RUFF := .venv/bin/ruff
RUFF_CONFIG := --config $(PKG)/pyproject.toml
LINT_PATHS := $(PKG) tests tools
# The typed public surface, checked by mypy (pyproject.toml [tool.mypy]).
MYPY_PACKAGES := siad_sim_nodes.core siad_sim_nodes.flight_software siad_sim_nodes.fsw

.PHONY: setup run test test-fast lint format

setup:
	tools/setup.sh

run: setup
	tools/env.sh .venv/bin/siad-sim run $(RUN_ARGS)

# The whole suite, every tier (what CI runs, through .ci/run), on 2 pytest-xdist workers:
# tests are independent (each graph test in its own ROS domain); PYTEST_ARGS="-n 0" runs serially.
test: setup
	tools/env.sh .venv/bin/python -m pytest -q -n 2 $(PYTEST_ARGS) tests

# The quick loop: the unit tier (core, pure modules, command-line errors in-process) without
# its few `slow` tests (those run in `make test`).
test-fast: setup
	tools/env.sh .venv/bin/python -m pytest -q -n 2 -m "not slow" $(PYTEST_ARGS) tests/unit

lint: setup
	$(RUFF) check $(RUFF_CONFIG) $(LINT_PATHS)
	$(RUFF) format --check $(RUFF_CONFIG) $(LINT_PATHS)
	cd $(PKG) && ../../.venv/bin/mypy --config-file pyproject.toml $(addprefix -p ,$(MYPY_PACKAGES))

format: setup
	$(RUFF) check --fix --exit-zero --quiet $(RUFF_CONFIG) $(LINT_PATHS)
	$(RUFF) format $(RUFF_CONFIG) $(LINT_PATHS)
