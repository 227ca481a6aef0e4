# The two commands of the README: `make demo` (the main job) and `make test`. Both set up .venv first.
VENV ?= .venv
PY := $(VENV)/bin/python
PYTEST_ARGS ?=

.PHONY: setup demo test bench lock clean

setup:
	@bash tools/setup_env.sh

demo: setup
	$(VENV)/bin/zone-group demo

# pytest exits 5 when it collected no test: that fails here like any other non-zero code.
test: setup
	$(PY) -m pytest test $(PYTEST_ARGS)

bench: setup
	$(VENV)/bin/zone-group bench all

lock: setup
	$(PY) tools/write_lock.py > requirements.lock

clean:
	rm -rf build out install log
