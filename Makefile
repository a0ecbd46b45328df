# friction_walk: the commands a user needs. See README.md.
SHELL := /bin/bash
.DEFAULT_GOAL := help
.PHONY: help setup test pytest rostest demo bench fixtures clean

help:
	@echo "make demo   - set up if needed, then plan and walk lab_cloth in PyBullet: out/demo/result.json + pictures"
	@echo "make test   - set up if needed, then run every test (pytest + rostest)"
	@echo "make setup  - install Debian packages, the .venv and build the catkin workspace (idempotent)"
	@echo "make bench  - print the benchmark figures"
	@echo "make fixtures - regenerate the bags in rosbag_fixtures/"
	@echo "make clean  - remove .venv, .catkin_ws and outputs"

setup:
	@tools/setup.sh

test: setup
	@tools/run_tests.sh

pytest: setup
	@tools/run_tests.sh pytest

rostest: setup
	@tools/run_tests.sh rostest

demo: setup
	@launch_scripts/friction_walk run-scenario scenarios/lab_cloth.yaml --out out/demo

bench: setup
	@source launch_scripts/env.sh && .catkin_ws/devel/lib/friction_walk/bench_friction_mesh && \
	  for b in bench/bench_*.py; do python "$$b" || exit 1; done

fixtures: setup
	@source launch_scripts/env.sh && python rosbag_fixtures/make_fixtures.py

clean:
	rm -rf .venv .catkin_ws out
