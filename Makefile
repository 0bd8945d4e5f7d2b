# deprover: `make mission` runs the main job, `make test` the test suite. Both set up whatever
# is missing first (venv with pinned wheels, colcon build) and are cheap when nothing changed.
SHELL := /bin/bash
.DEFAULT_GOAL := help
PYTEST_ARGS ?=

.PHONY: help setup build test mission bench clean

help:
	@echo "make mission   set up, then run the default mission (scripts/deprover mission)"
	@echo "make test      set up, then run the pytest suite"
	@echo "make bench     set up, then print the benchmarks (scripts/deprover bench)"
	@echo "make setup     only set up (venv, pinned wheels, colcon build)"
	@echo "make clean     remove build outputs (keeps the venv)"

setup:
	@bash scripts/setup.sh

build: setup

test: setup
	@source scripts/env.sh && python -m pytest tests $(PYTEST_ARGS)

mission: setup
	@scripts/deprover mission

bench: setup
	@scripts/deprover bench

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log
