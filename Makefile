# The README's two commands: `make demo` (main job) and `make test` (layer contracts, then the
# tests). Both set up first.
SHELL := /bin/bash
ROOT := $(abspath .)
ENV := source $(ROOT)/ros_ws/install/setup.bash &&

.PHONY: setup demo test bench clean
setup:
	@bash scripts/setup.sh

demo: setup
	@$(ENV) DEMO_SET="$(DEMO_SET)" DEMO_PROBLEM="$(PROBLEM)" python scripts/demo.py

test: setup
	@$(ENV) PYTHONPATH=$(ROOT)/src/orbit_opt_nodes:$$PYTHONPATH lint-imports --no-cache .importlinter
	@$(ENV) python -m pytest -q tests $(PYTEST_ARGS)

bench: setup
	@$(ENV) python bench/evaluator.py

clean:
	rm -rf ros_ws/build ros_ws/install ros_ws/log ros_ws/.orbit_opt_build
