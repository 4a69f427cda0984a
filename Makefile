# bolt_vib_ros: one command to set up and run, one to set up and test.
# DDS discovery stays on this machine's loopback in every target.
SHELL := /bin/bash
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
# One ROS_DOMAIN_ID per make run, from the safe range 0-101 on Linux (1-101: not the
# default 0), computed once (`:=`) so that what `make run` prints is what the node gets.
ifeq ($(origin ROS_DOMAIN_ID),undefined)
ROS_DOMAIN_ID := $(shell echo $$(( $$$$ % 101 + 1 )))
endif
export ROS_DOMAIN_ID
export PYTHONPATH := $(CURDIR)$(if $(PYTHONPATH),:$(PYTHONPATH))


VENV := .venv
# Where a ROS distro is sourced (rclpy importable by python3), use it instead of the wheels.
SYSTEM_ROS := $(shell [ -n "$$ROS_DISTRO" ] && python3 -c 'import rclpy' 2>/dev/null && echo yes)
ifeq ($(SYSTEM_ROS),yes)
PY := python3
STAMP :=
else
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
endif

PARAMS ?= config/params.yaml
ARGS ?=

.PHONY: help venv run test test-slow test-bounds bench soak colcon clean

help:
	@echo 'make run    - set up .venv (first time) and run sim_node with $(PARAMS) until Ctrl-C'
	@echo 'make test   - set up .venv (first time) and run the test suite'
	@echo 'make study  - reproduce Table 1 (python -m bolt_vib_ros.study --preset table1)'
	@echo 'make ci-studies - Table 1 and the levels preset, checked against the paper (CI step)'
	@echo 'make bench  - print the speed benchmark'

$(VENV)/.installed: requirements.txt
	python3 -m venv $(VENV)
	$(VENV)/bin/pip install -q --upgrade pip
	$(VENV)/bin/pip install -q -r requirements.txt
	touch $@

venv: $(STAMP)

run: $(STAMP)
	@echo "sim_node on ROS_DOMAIN_ID=$(ROS_DOMAIN_ID), discovery $(ROS_AUTOMATIC_DISCOVERY_RANGE) (make run ROS_DOMAIN_ID=N to choose)"
	$(PY) -m bolt_vib_ros.sim_node --ros-args --params-file $(PARAMS) $(ARGS)

test: $(STAMP)
	$(PY) -m pytest -q $(ARGS)

test-slow: $(STAMP)
	$(PY) -m pytest -q -m slow $(ARGS)

# The suite with numba's bounds checks on (an index past an array raises IndexError instead
# of corrupting memory), compiled into a cache of its own so the normal one stays unchecked.
test-bounds: $(STAMP)
	NUMBA_BOUNDSCHECK=1 NUMBA_CACHE_DIR=$(CURDIR)/.numba-boundscheck $(PY) -m pytest -q $(ARGS)

bench: $(STAMP)
	$(PY) -m bolt_vib_ros.bench $(ARGS)

soak: $(STAMP)
	$(PY) -m bolt_vib_ros.bench soak $(ARGS)

colcon: $(STAMP)
	rm -rf /tmp/bolt_vib_ros_ws && mkdir -p /tmp/bolt_vib_ros_ws/src
	ln -s $(CURDIR) /tmp/bolt_vib_ros_ws/src/bolt_vib_ros
	cd /tmp/bolt_vib_ros_ws && PATH=$(CURDIR)/$(VENV)/bin:$$PATH colcon build --symlink-install

clean:
	rm -rf build install log .pytest_cache .numba_cache results

# --- studies (python -m bolt_vib_ros.study; README "Your own study") ---------------------------
# Each target starts its folder afresh (a study refuses to overwrite one; --resume continues it).
.PHONY: study study-levels ci-studies

study: $(STAMP)
	rm -rf results/table1
	$(PY) -m bolt_vib_ros.study --preset table1 --out results/table1 $(ARGS)

study-levels: $(STAMP)
	rm -rf results/levels
	$(PY) -m bolt_vib_ros.study --preset levels --out results/levels $(ARGS)

# CI: the whole Table 1 and the levels preset, checked (--check): Table 1 needs 10 of 12 rows
# within 0.2 N of the paper with the sign right, misses only at 12 and 15 N (known); levels
# needs every level to run and the paper's "first loosening, then tightening" as A rises.
ci-studies: $(STAMP)
	rm -rf results/ci
	$(PY) -m bolt_vib_ros.study --preset table1 --out results/ci/table1 --check --progress lines $(ARGS)
	$(PY) -m bolt_vib_ros.study --preset levels --out results/ci/levels --check --progress lines $(ARGS)
# ---- loosening monitor (issue 11) ----
.PHONY: run-monitored bench-monitor

run-monitored: $(STAMP)
	@echo "bolts and monitors on ROS_DOMAIN_ID=$(ROS_DOMAIN_ID), discovery $(ROS_AUTOMATIC_DISCOVERY_RANGE) (ARGS='--bolts bolt_1,bolt_2 --preloads 45,20' for more)"
	$(PY) -m bolt_vib_ros.monitor.run $(ARGS)

bench-monitor: $(STAMP)
	$(PY) -m bolt_vib_ros.bench monitor $(ARGS)
# ---- dashboard (issue 12): the bolt and its live dashboard together
DASHBOARD_PORT ?= 8080
.PHONY: dashboard
dashboard: $(STAMP)
	@echo "sim_node + dashboard on ROS_DOMAIN_ID=$(ROS_DOMAIN_ID): open http://127.0.0.1:$(DASHBOARD_PORT)/ (Ctrl-C stops both)"
	@$(PY) -m bolt_vib_ros.sim_node --ros-args --params-file $(PARAMS) & SIM=$$!; \
	$(PY) -m bolt_vib_ros.dashboard --ros-args -p port:=$(DASHBOARD_PORT) $(ARGS); CODE=$$?; \
	for i in $$(seq 30); do kill -0 $$SIM 2>/dev/null || break; sleep 0.1; done; \
	kill -INT $$SIM 2>/dev/null; wait $$SIM; exit $$CODE
