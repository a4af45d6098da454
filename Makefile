# SlipGuard: the two commands a user needs are `make demo` and `make test`.
SHELL := /bin/bash
.DEFAULT_GOAL := help
ENV := source ./setup.bash &&

.PHONY: help setup build test lint demo bench lock clean

help:
	@echo "make demo   set up when needed, then replay a slip trial through the pipeline"
	@echo "make test   set up when needed, then ruff, mypy, unit and ROS integration tests"
	@echo "make bench  set up when needed, then run the benchmarks under bench/"
	@echo "make setup  create .venv, install pinned dependencies, colcon build, write setup.bash"

setup:
	@scripts/setup.sh

build: setup

test: setup
	@$(ENV) scripts/run_tests.sh $(PYTEST_ARGS)

lint: setup
	@$(ENV) ruff check src test bench conftest.py

demo: setup
	@$(ENV) scripts/demo.sh

bench: setup
	@$(ENV) scripts/bench.sh

# Re-resolve the pinned constraints from requirements.txt in a scratch venv (review the diff).
lock:
	@rm -rf .lock-venv && python3 -m venv .lock-venv && \
	 .lock-venv/bin/pip install -q -r requirements.txt && \
	 { head -n 2 constraints.txt; .lock-venv/bin/pip freeze --all | grep -v -E '^(pip|wheel)=='; } > constraints.new && \
	 mv constraints.new constraints.txt && rm -rf .lock-venv

clean:
	rm -rf build install log setup.bash .colcon-build.out
