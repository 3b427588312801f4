# The project's entry points. `make demo` and `make test` work on a fresh machine with
# Python 3.11+ (they create .venv and install everything pinned).
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
PACKAGES := ./auv_common ./auv_adaptive_control ./auv_trajectory ./auv_sim_plant ./auv_bag \
  ./auv_bringup
# ament index of the venv, so `ros2 run`-style lookups (and message definitions) resolve
export AMENT_PREFIX_PATH := $(abspath $(VENV))
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
# the demo's ROS domain: the user's ROS_DOMAIN_ID when set, else 17 (outside the domains
# the tests (31-33, 40-99) and the benchmarks (100-109, 120-129) take)
DEMO_DOMAIN ?= $(or $(ROS_DOMAIN_ID),17)

.PHONY: venv install demo test test-fast bench lint clean paper-table config matrix figures \
  performance-doc docs

$(VENV)/.deps: requirements.txt requirements-test.txt
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r requirements.txt -r requirements-test.txt
	touch $@

venv: $(VENV)/.deps

install: venv
	$(PY) -m pip install --quiet --no-deps --no-build-isolation --force-reinstall $(PACKAGES)

demo: install
	ROS_DOMAIN_ID=$(DEMO_DOMAIN) $(VENV)/bin/auv-sim --scenario paper-circle --plant paper \
	  --law paper --gamma paper --alpha0 0.5 --start origin --transport dds --clock lockstep \
	  --summary bags/last-summary.json

test: install
	$(VENV)/bin/pytest

# the tests that start no DDS and run no long simulation (see pytest.ini's markers), on
# every CPU: without DDS they need no domain or timing of their own
test-fast: install
	$(VENV)/bin/pytest -m "not dds and not slow" -n auto

lint: venv
	$(VENV)/bin/ruff check .

clean:
	rm -rf $(VENV) build */build */*.egg-info .pytest_cache

paper-table: install
	$(PY) bench/paper_table.py --readme README.md

SOURCES_PATH := auv_common:auv_adaptive_control:auv_sim_plant:auv_trajectory:auv_bag:auv_bringup

config: venv
	PYTHONPATH=$(SOURCES_PATH) $(PY) -m auv_bringup.write_config

# the parts of docs/ the code defines (topic QoS, auv-sim's flags), between their markers
docs: venv
	PYTHONPATH=$(SOURCES_PATH) $(PY) tools/docs.py

bench: install
	$(PY) bench/run_all.py

# docs/performance.md and docs/figures/latency.png from the JSON that make bench wrote
# (kept beside the page as docs/performance.json)
performance-doc: venv
	cp bench/results/bench.json docs/performance.json
	$(PY) bench/performance_doc.py --json docs/performance.json

# the README's gallery, docs/figures/*.png, from offline runs of the paper's cases
figures: install
	$(PY) bench/gallery.py

matrix: install
	$(PY) bench/matrix.py --doc docs/control.md
