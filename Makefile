# The two commands of the README: `make demo` (the main job) and `make test` (lint, types, tests). Both set up
# .venv first.
VENV ?= .venv
PY := $(VENV)/bin/python
# Three workers: most tests wait on DDS discovery and child processes rather than compute, so they overlap well on
# two cores (the suite takes about half the time of a serial run). Files stay whole on one worker.
PYTEST_ARGS ?= -n 3 --dist loadfile

.PHONY: setup demo lint test bench lock clean

setup:
	@bash tools/setup_env.sh

demo: setup
	$(VENV)/bin/zone-group demo

# The checked style: ruff (rules in ruff.toml) over the whole repository, mypy (settings in mypy.ini) over the
# package and tools/. Both must pass before the tests run.
lint: setup
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy

# pytest exits 5 when it collected no test: that fails here like any other non-zero code.
test: setup lint
	$(PY) -m pytest test $(PYTEST_ARGS)

bench: setup
	$(VENV)/bin/zone-group bench all

lock: setup
	$(PY) tools/write_lock.py > requirements.lock

clean:
	rm -rf build out install log
