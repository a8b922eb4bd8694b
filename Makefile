# The two commands of the quick start: `make demo` and `make test`.
# Everything they need is installed here, from the package registries only.

# The interpreter the lock was made for (pyproject's requires-python: 3.11).
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
# uv, pinned with hashes in requirements-uv.txt, in a virtual environment of its own
TOOLS := .tools
UV := $(TOOLS)/bin/uv
STAMP := $(VENV)/.installed
# every extra the product and its tests need, exactly as uv.lock pins them
EXTRAS := --extra all --extra dev
export UV_PROJECT_ENVIRONMENT := $(VENV)
export UV_PYTHON_DOWNLOADS := never
export OMP_WAIT_POLICY ?= passive
export PYTHONDONTWRITEBYTECODE :=

.PHONY: help setup lock lock-check compile demo test test-fast lint bench bench-shards reproduce browser-deps clean

help:
	@echo "make demo    set up and run the ground station with 10 simulated vehicles"
	@echo "make test    set up and run lint, type checks and the whole test suite"
	@echo "make bench   planner and simulator benchmarks (tables + JSON in artifacts/)"
	@echo "make lint    ruff, mypy --strict and the import contracts"
	@echo "make lock    re-resolve uv.lock on purpose (then make test, and fix what new versions report)"
	@echo "make bench-shards  a thousand vehicles over ten planner shards and centralized (JSON in artifacts/)"
	@echo "make reproduce  the paper's figures, PI against iLQG (JSON + PNG in artifacts/reproduce/)"

$(UV): requirements-uv.txt
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info[:2] == (3, 11) else "uv.lock is made for Python 3.11; run make PYTHON=/path/to/python3.11")'
	$(PYTHON) -m venv $(TOOLS)
	$(TOOLS)/bin/python -m pip install --quiet --require-hashes -r requirements-uv.txt
	touch $(UV)

# pyproject.toml and uv.lock must agree: uv refuses (--locked) rather than re-resolve.
lock-check: $(UV)
	@$(UV) lock --check --python $(PYTHON) || { \
	  echo "uv.lock does not match pyproject.toml: run 'make lock' and commit uv.lock" >&2; exit 1; }

$(STAMP): pyproject.toml uv.lock | $(UV)
	$(UV) sync --locked $(EXTRAS) --python $(PYTHON)
	$(BIN)/python -m groundstation.provenance record uv.lock
	touch $(STAMP)

setup: $(STAMP)

lock: $(UV)
	$(UV) lock --upgrade --python $(PYTHON)

# numba's compiled kernels, cached beside the sources: a cold compile of the
# planner takes over a minute on 2 cores, a cached load a second or two.
compile: setup
	$(BIN)/simulator compile
	$(BIN)/groundstation compile

# Debian's Chromium for the browser test (Playwright's own download cannot work
# here), nftables, curl and iproute2 for the network fault tests. Installed only when missing and
# when we are root; otherwise those tests skip with their reason.
SYSTEM_PACKAGES := chromium:chromium nft:nftables curl:curl ip:iproute2
browser-deps:
	@missing=""; for pair in $(SYSTEM_PACKAGES); do \
	  command -v $${pair%%:*} >/dev/null 2>&1 || missing="$$missing $${pair##*:}"; \
	done; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = "0" ]; then \
	    echo "installing Debian's$$missing for the browser and network fault tests"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing >/dev/null; \
	  else \
	    echo "missing$$missing and not root: the tests needing them will be skipped"; \
	  fi; \
	fi

demo: compile
	$(BIN)/groundstation demo --vehicles 10 --scenario holding

lint: setup
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy
	$(BIN)/lint-imports

# The planner's outcome tests (ring, formation, scenarios, the paper's experiments)
# once more at numba's default 256-bit width where the host has AVX-512, since the
# planner then compiles 512-bit lanes whose noise streams differ (planner/simd.py).
PLANNER_OUTCOME_TESTS := tests/unit/scenarios tests/unit/planner/test_closed_loop.py \
  tests/unit/planner/test_scenarios.py tests/unit/reproduce

test: lock-check compile browser-deps lint
	$(BIN)/pytest -q
	@if grep -qw avx512f /proc/cpuinfo; then \
	  echo "AVX-512 here: the planner's outcome tests again with 256-bit kernels"; \
	  PI_SWARM_VECTOR_BITS=256 $(BIN)/pytest -q $(PLANNER_OUTCOME_TESTS); \
	fi

test-fast: setup
	$(BIN)/pytest -q -m "not integration and not browser and not slow"

PEERS := torch==2.13.0 pytorch-mppi==0.9.1
bench: compile browser-deps
	mkdir -p artifacts
	@# the peers (torch's CPU build, pytorch-mppi) for the comparison column, outside the
	@# lock: torch's CPU build is not on PyPI, and pip takes it where a machine has it; the
	@# bench leaves that column out when they cannot be installed
	-$(PYTHON) -m pip --python $(BIN)/python install --quiet $(PEERS) || echo "peers not installed: no pytorch-mppi column"
	$(BIN)/groundstation bench planner --json artifacts/bench-planner.json
	$(BIN)/groundstation bench planner --agents 100 --samples 10000 --mode swarm --repeat 20 --json artifacts/bench-planner-swarm100.json
	$(BIN)/groundstation bench planner --table --repeat 10 --json artifacts/bench-planner-table.json
	$(BIN)/groundstation --log-level WARNING bench flight --vehicles 10 --seeds 0,1,2 --duration 90 --json artifacts/bench-flight.json
	@# the centralized planner against 2, 4 and 10 planner shards, 100 vehicles
	$(BIN)/groundstation --log-level WARNING bench flight --vehicles 100 --duration 30 --seeds 0 --shards 0,2,4,10 --samples 2000 --json artifacts/bench-shards-100.json
	$(BIN)/simulator bench --vehicles 100 --rate 200 --duration 10 --json artifacts/bench-simulator.json
	$(BIN)/groundstation --log-level WARNING bench scenarios --json artifacts/bench-scenarios.json
	@# what open operator pages cost the planner (docs/operator-ui.md): three viewers
	@# that read what a page is sent (browsers elsewhere), then Chromium tabs on this
	@# machine, split and shared; needs Debian's chromium (browser-deps installs it as
	@# root), else it says so and the other figures still stand
	$(BIN)/groundstation --log-level WARNING bench ui --vehicles 10 --tabs 3 --duration 60 --viewer socket --placement shared --repeat 3 --json artifacts/bench-ui-sockets.json
	-$(BIN)/groundstation --log-level WARNING bench ui --vehicles 10 --tabs 3 --duration 60 --json artifacts/bench-ui.json
	-$(BIN)/groundstation --log-level WARNING bench ui --vehicles 100 --tabs 1 --duration 60 --placement shared --json artifacts/bench-ui-100.json

# A thousand vehicles over ten planner shards and the centralized planner, on virtual time
# (docs/planner-shards.md: about 20 minutes on 2 cores); not part of `make bench`.
bench-shards: compile
	mkdir -p artifacts
	$(BIN)/groundstation --log-level WARNING bench flight --vehicles 1000 --duration 20 --seeds 0 --shards 10,0 --samples 1000 --json artifacts/bench-shards-1000.json

# The paper's experiments at full size (docs/reproduction.md: about half an hour
# on 2 cores); not part of `make test` or `make bench`.
reproduce: compile
	mkdir -p artifacts/reproduce
	$(BIN)/groundstation --log-level ERROR reproduce all --size full --out artifacts/reproduce

clean:
	rm -rf $(VENV) $(TOOLS) build *.egg-info .mypy_cache .ruff_cache .pytest_cache artifacts
