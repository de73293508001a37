# airspring workspace: `make` sets up and builds, `make demo` runs a test, `make test` runs every test.
SHELL := /bin/bash
.DEFAULT_GOAL := build

PYTHON ?= python3.11
VENV := .venv
STAMP := $(VENV)/.requirements-installed
ENV := . ./env.sh &&
COLCON_FLAGS ?= --symlink-install --event-handlers console_cohesion- summary-

.PHONY: build demo test tools clean bench mutation

tools:
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "make: $(PYTHON) not found. Install Python 3.11 (Debian/Ubuntu: apt-get install python3.11 python3.11-venv python3.11-dev; or pyenv install 3.11) or run make PYTHON=/path/to/python3.11" >&2; exit 1; }
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info[:2] == (3, 11) else 1)' || { echo "make: $(PYTHON) is not Python 3.11; the ROS 2 Jazzy wheels are cp311 only. Run make PYTHON=/path/to/python3.11" >&2; exit 1; }
	@$(PYTHON) -c 'import sysconfig, os, sys; sys.exit(0 if os.path.exists(os.path.join(sysconfig.get_paths()["include"], "Python.h")) else 1)' || { echo "make: Python.h for $(PYTHON) is missing (needed to build the interfaces). Install python3.11-dev" >&2; exit 1; }
	@command -v cmake >/dev/null 2>&1 || { echo "make: cmake not found. Install it: apt-get install cmake (3.22 or newer)" >&2; exit 1; }
	@command -v cc >/dev/null 2>&1 || command -v gcc >/dev/null 2>&1 || { echo "make: no C compiler (cc/gcc) found. Install it: apt-get install build-essential" >&2; exit 1; }
	@command -v c++ >/dev/null 2>&1 || command -v g++ >/dev/null 2>&1 || { echo "make: no C++ compiler (c++/g++) found. Install it: apt-get install build-essential" >&2; exit 1; }

$(VENV)/bin/python: | tools
	$(PYTHON) -m venv $(VENV)

$(STAMP): requirements.txt | $(VENV)/bin/python
	@echo 'installing the pinned requirements into $(VENV) (about a minute on a fresh machine)'
	@$(VENV)/bin/python -m pip install --quiet --disable-pip-version-check -r requirements.txt 2>&1 | grep -v '^WARNING: Location' ; test $${PIPESTATUS[0]} -eq 0
	$(VENV)/bin/python scripts/repoint_cmake.py
	touch $(STAMP)

# The packages' bytecode, written once here: a process started with PYTHONDONTWRITEBYTECODE=1
# (as on this project's machine) would otherwise compile all of them again at every start
# (bench/README.md). A changed source is recompiled by Python itself (its mtime check).
build: tools $(STAMP)
	@$(ENV) colcon build $(COLCON_FLAGS) 2>&1 | tail -n 5; test $${PIPESTATUS[0]} -eq 0
	@$(ENV) python -m compileall -q -j 0 build/airspring_*/airspring_*/ \
		install/airspring_msgs/lib/python3.11/site-packages

demo: build
	$(ENV) airspring run --case paper-step-10kN

test: build
	$(ENV) python -m pytest

# Mutation testing of the pure-Python core (docs/testing.md): mutmut (requirements-mutation.txt) is
# installed into .mutation-site/ beside the shared .venv, then run from src/airspring_core, where
# setup.cfg [mutmut] names the modules and the tests. Not part of `make test`.
MUTATION_SITE := .mutation-site
$(MUTATION_SITE)/.installed: requirements-mutation.txt | $(STAMP)
	$(VENV)/bin/python -m pip install --quiet --disable-pip-version-check --target $(MUTATION_SITE) -r requirements-mutation.txt 2>&1 | grep -v '^WARNING: Location' ; test $${PIPESTATUS[0]} -eq 0
	touch $@

# MUTANTS='airspring_core.loads.*' runs one module's mutants and keeps the results of earlier
# runs (docs/testing.md runs them module by module); without it every module, from scratch.
MUTANTS ?=
MUTATION_CHILDREN ?= 1
mutation: build $(MUTATION_SITE)/.installed
	$(ENV) cd src/airspring_core && $(if $(MUTANTS),,rm -rf mutants &&) \
	  PYTHONPATH=$(CURDIR)/$(MUTATION_SITE):$$PYTHONPATH python -m mutmut run \
	    --max-children $(MUTATION_CHILDREN) $(MUTANTS) ; \
	  PYTHONPATH=$(CURDIR)/$(MUTATION_SITE):$$PYTHONPATH python -m mutmut results

bench: build
	$(ENV) python bench/core.py

clean:
	rm -rf build install log
