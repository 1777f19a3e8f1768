# ros_fdsmc: two commands do all set-up on a fresh machine with Python 3.11 and make.
#   make demo   create .venv, install, run the default master-slave scenario end to end
#   make test   create .venv, install with the test extra, run the tests (not the soak)
#   make soak   the 600 s soak run (tests/soak, marker soak; tens of minutes)
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   ?= .venv
BIN    := $(VENV)/bin
PIP    := $(BIN)/python -m pip
# `make demo DOMAIN=N`: the graph runs on ROS_DOMAIN_ID N (default: the first id no other
# ros-fdsmc run on this machine holds).
ifdef DOMAIN
export ROS_FDSMC_DOMAIN_ID := $(DOMAIN)
endif
# Keep DDS on this machine for everything make starts.
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
export PYTHONDONTWRITEBYTECODE = 1

.PHONY: demo test soak bench lint clean venv

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(PIP) install --quiet -e .
	touch $@

$(VENV)/.installed-test: pyproject.toml | $(BIN)/python
	$(PIP) install --quiet -e '.[test]'
	touch $@ $(VENV)/.installed

venv: $(VENV)/.installed

demo: $(VENV)/.installed
	$(BIN)/ros-fdsmc reproduce --demo

test: $(VENV)/.installed-test
	$(BIN)/python -m pytest -q -m "not soak"

soak: $(VENV)/.installed-test
	$(BIN)/python -m pytest -q -s -m soak tests/soak

bench: $(VENV)/.installed
	$(BIN)/ros-fdsmc bench --json

lint: $(VENV)/.installed-test
	$(BIN)/ruff check ros_fdsmc tests launch_scripts

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache *.egg-info
