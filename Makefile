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

.PHONY: help venv run run-monitored dashboard colcon test test-slow test-bounds \
	study study-levels ci-studies bench soak bench-monitor clean

# `make help` prints every target that has a `## group: text` line, in its group.
help:
	@awk -F': ' '/^[a-z-]+:/ {t=$$1; sub(/:.*/, "", t)} /^## / {sub(/^## /, ""); g=$$1; sub(/^[a-z]+: /, ""); \
	  rows[g]=rows[g] sprintf("  make %-14s %s\n", t, $$0)} \
	  END {n=split("run test studies benches tools", o, " "); \
	  for (i=1; i<=n; i++) printf "%s:\n%s", o[i], rows[o[i]]}' $(MAKEFILE_LIST)

$(VENV)/.installed: requirements.txt
	python3 -m venv $(VENV)
	$(VENV)/bin/pip install -q --upgrade pip
	$(VENV)/bin/pip install -q -r requirements.txt
	touch $@
	-$(VENV)/bin/python -m bolt_vib_ros.core.warm

venv: $(STAMP)
## tools: set up .venv (ROS 2 Jazzy wheels, numba, the test tools); the other targets do it first

# ---- run ----------------------------------------------------------------------------------------
run: $(STAMP)
## run: the bolt (sim_node) with config/params.yaml until Ctrl-C; ARGS='-p preload:=45.0' to change it
	@echo "sim_node on ROS_DOMAIN_ID=$(ROS_DOMAIN_ID), discovery $(ROS_AUTOMATIC_DISCOVERY_RANGE) (make run ROS_DOMAIN_ID=N to choose)"
	$(PY) -m bolt_vib_ros.sim_node --ros-args --params-file $(PARAMS) $(ARGS)

run-monitored: $(STAMP)
## run: bolts with their loosening monitors (ARGS='--bolts bolt_1,bolt_2 --preloads 45,20')
	@echo "bolts and monitors on ROS_DOMAIN_ID=$(ROS_DOMAIN_ID), discovery $(ROS_AUTOMATIC_DISCOVERY_RANGE)"
	$(PY) -m bolt_vib_ros.monitor.run $(ARGS)

DASHBOARD_PORT ?= 8080
dashboard: $(STAMP)
## run: the bolt and its live dashboard on http://127.0.0.1:8080/ (DASHBOARD_PORT=...)
	@echo "sim_node + dashboard on ROS_DOMAIN_ID=$(ROS_DOMAIN_ID): open http://127.0.0.1:$(DASHBOARD_PORT)/ (Ctrl-C stops both)"
	@$(PY) -m bolt_vib_ros.sim_node --ros-args --params-file $(PARAMS) & SIM=$$!; \
	$(PY) -m bolt_vib_ros.dashboard --ros-args -p port:=$(DASHBOARD_PORT) $(ARGS); CODE=$$?; \
	for i in $$(seq 30); do kill -0 $$SIM 2>/dev/null || break; sleep 0.1; done; \
	kill -INT $$SIM 2>/dev/null; wait $$SIM; exit $$CODE

colcon: $(STAMP)
## run: colcon-build the package in /tmp/bolt_vib_ros_ws (for ros2 run / ros2 launch)
	rm -rf /tmp/bolt_vib_ros_ws && mkdir -p /tmp/bolt_vib_ros_ws/src
	ln -s $(CURDIR) /tmp/bolt_vib_ros_ws/src/bolt_vib_ros
	cd /tmp/bolt_vib_ros_ws && PATH=$(CURDIR)/$(VENV)/bin:$$PATH colcon build --symlink-install

# ---- test ---------------------------------------------------------------------------------------
test: $(STAMP)
## test: the test suite (ARGS='test/core' for one package)
	$(PY) -m pytest -q $(ARGS)

test-slow: $(STAMP)
## test: the slow tests (Table 1 rows that settle slowly, the 20-trial Ctrl-C test)
	$(PY) -m pytest -q -m slow $(ARGS)

# Numba's bounds checks on (an index past an array raises IndexError instead of corrupting
# memory), compiled into a cache of its own so the normal one stays unchecked.
test-bounds: $(STAMP)
## test: the suite with numba's bounds checks on
	NUMBA_BOUNDSCHECK=1 NUMBA_CACHE_DIR=$(CURDIR)/.numba-boundscheck $(PY) -m pytest -q $(ARGS)

# ---- studies (python -m bolt_vib_ros.study; docs/study.md) --------------------------------------
# Each target starts its folder afresh (a study refuses to overwrite one; --resume continues it).
study: $(STAMP)
## studies: reproduce Table 1 of the paper into results/table1
	rm -rf results/table1
	$(PY) -m bolt_vib_ros.study --preset table1 --out results/table1 $(ARGS)

study-levels: $(STAMP)
## studies: the vibration-level sweep into results/levels
	rm -rf results/levels
	$(PY) -m bolt_vib_ros.study --preset levels --out results/levels $(ARGS)

# --check: Table 1 needs 10 of 12 rows within 0.2 N of the paper with the sign right, misses only
# at 12 and 15 N (known); levels needs every level to run and "first loosening, then tightening".
ci-studies: $(STAMP)
## studies: Table 1 and the levels preset, checked against the paper (the CI step)
	rm -rf results/ci
	$(PY) -m bolt_vib_ros.study --preset table1 --out results/ci/table1 --check --progress lines $(ARGS)
	$(PY) -m bolt_vib_ros.study --preset levels --out results/ci/levels --check --progress lines $(ARGS)

# ---- benches (python -m bolt_vib_ros.bench COMMAND; docs/speed.md) ------------------------------
bench: $(STAMP)
## benches: the integrator's speed (bench kernel; ARGS='--smoke' for a short run)
	$(PY) -m bolt_vib_ros.bench $(ARGS)

soak: $(STAMP)
## benches: the node under load and over time (bench soak)
	$(PY) -m bolt_vib_ros.bench soak $(ARGS)

bench-monitor: $(STAMP)
## benches: the monitor's CPU and reaction (bench monitor)
	$(PY) -m bolt_vib_ros.bench monitor $(ARGS)

clean:
## tools: remove build output, caches and results
	rm -rf build install log .pytest_cache .numba_cache results
