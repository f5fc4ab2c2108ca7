# Two commands do all set-up on a fresh machine: `make demo` and `make test`.
# The venv is (re)built only when requirements.txt or the package metadata change.
PYTHON ?= python3
VENV := .venv
STAMP := $(VENV)/.bearing_health-installed
BIN := $(VENV)/bin
# A private DDS domain per run so that parallel runs do not hear each other.
ROS_DOMAIN_ID ?= $(shell echo $$(( $$$$ % 100 + 100 )))
export AMENT_PREFIX_PATH := $(CURDIR)/$(VENV)
export ROS_PYTHON_CHECK_FIELDS := 1
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export NUMBA_CACHE_DIR := $(CURDIR)/$(VENV)/numba-cache
PYTEST_ARGS ?=

.PHONY: venv demo test test-fast bench clean

venv: $(STAMP)

$(STAMP): requirements.txt setup.py setup.cfg package.xml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -r requirements.txt
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-deps \
		--no-build-isolation -e .
	$(BIN)/python tools/ament_layout.py $(VENV) .
	@touch $(STAMP)

demo: $(STAMP)
	ROS_DOMAIN_ID=$(ROS_DOMAIN_ID) $(BIN)/bearing-health demo

test: $(STAMP)
	$(BIN)/python tools/ament_layout.py $(VENV) .
	ROS_DOMAIN_ID=$(ROS_DOMAIN_ID) $(BIN)/python -m pytest -q $(PYTEST_ARGS) test

test-fast: $(STAMP)
	ROS_DOMAIN_ID=$(ROS_DOMAIN_ID) $(BIN)/python -m pytest -q -m "not slow" $(PYTEST_ARGS) test

# One BLAS thread: the figures are per core (the goals say "on one core").
bench: $(STAMP)
	OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 ROS_DOMAIN_ID=$(ROS_DOMAIN_ID) $(BIN)/bearing-health bench

clean:
	rm -rf $(VENV) build install log *.egg-info
