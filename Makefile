# dual_arm_htn: `make demo` and `make test` do every missing set-up step themselves (Debian packages,
# the venv, the catkin build) and are idempotent: a second run installs nothing and rebuilds only what
# changed. Run as root on Debian 12 (or with sudo available).
SHELL := /bin/bash
.SHELLFLAGS := -eo pipefail -c
ROOT := $(abspath .)
# The catkin workspace. Its src/ links back to this folder, which is the package: roslib's search of a
# package's files (roslaunch/rostest <package> <file>, node types) walks the package folder, links
# included, and skips only hidden folders; a visible workspace inside the package would make it find
# every file twice. Hence a hidden folder (or WS=... anywhere outside this folder).
WS ?= $(ROOT)/build/.ws
VENV := $(ROOT)/.venv
STAMPS := $(ROOT)/build/stamps
OUT ?= $(ROOT)/out
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
JOBS ?= 2
# Seeds per (scenario, strategy) of make bench (the paper ran five).
SEEDS ?= 5
# make bench SCHEDULER=tcp://host:port: the runs go to that Dask distributed scheduler's workers
# (each started with make bench-worker) instead of JOBS at once on this machine.
SCHEDULER ?=
# Extra CMake flags, e.g. CMAKE_ARGS=-DBUILD_MOTION_PLANNER=OFF for a Python-only workspace.
CMAKE_ARGS ?=
# Every ROS command runs with the workspace sourced and the venv's python3 first on PATH, on the
# loopback interface unless the user set ROS_IP or ROS_HOSTNAME (ROS 1 has no authentication: a node
# listening on every interface offers its topics and services to the whole network), with a master
# on 127.0.0.1 unless ROS_MASTER_URI is set (the tests and benchmarks start private masters anyway).
LOOPBACK := [ -n "$${ROS_IP}$${ROS_HOSTNAME}" ] || export ROS_IP=127.0.0.1; \
       export ROS_MASTER_URI=$${ROS_MASTER_URI:-http://$${ROS_HOSTNAME:-$$ROS_IP}:11311};
RUN := source $(WS)/devel/setup.bash && $(LOOPBACK) export PATH=$(VENV)/bin:$$PATH \
       ROS_HOME=$(ROOT)/build/ros_home PYTHONDONTWRITEBYTECODE=1 &&

# catkin bakes the workspaces on CMAKE_PREFIX_PATH at configure time into the setup files it writes
# (devel and install) and chains them: run it with none of the caller's sourced workspaces (this one
# included), so that the workspace rests on the system's ROS in /usr alone, whatever the shell had.
CATKIN_MAKE := env -u CMAKE_PREFIX_PATH -u ROS_PACKAGE_PATH -u PYTHONPATH -u LD_LIBRARY_PATH \
       -u PKG_CONFIG_PATH catkin_make -j$(JOBS)

.PHONY: all setup build lint format test test-unit test-gtest test-rostest test-system demo demo-rviz demo-world bench-sim bench-markers bench-motion \
        bench-perception bench-plan bench-startup bench bench-table bench-worker soak urdf clean

all: build

$(STAMPS)/debian: requirements-debian.txt
	@missing=$$(for p in $$(grep -v '^#' $< ); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing" ]; then echo "installing Debian packages:" $$missing; \
	  $(SUDO) apt-get update -q && DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -q \
	    --no-install-recommends $$missing; fi
	@mkdir -p $(STAMPS) && touch $@

$(STAMPS)/venv: requirements.txt $(STAMPS)/debian
	@[ -x $(VENV)/bin/python3 ] || /usr/bin/python3 -m venv --system-site-packages $(VENV)
	$(VENV)/bin/pip install -q --disable-pip-version-check -r requirements.txt
	@touch $@

setup: $(STAMPS)/venv

build: setup
	@# A workspace left at build/ws by an older checkout links back to the package as well: remove it.
	@[ ! -L $(ROOT)/build/ws/src/dual_arm_htn ] || rm -rf $(ROOT)/build/ws
	@mkdir -p $(WS)/src $(ROOT)/build && touch $(ROOT)/build/CATKIN_IGNORE $(ROOT)/build/rospack_nosubdirs
	@[ -L $(WS)/src/dual_arm_htn ] || ln -s $(ROOT) $(WS)/src/dual_arm_htn
	@# control_msgs (message definitions only) is a package of its own: catkin does not look for
	@# packages inside one, so it is linked into the workspace beside dual_arm_htn.
	@[ -L $(WS)/src/control_msgs ] || ln -s $(ROOT)/control_msgs $(WS)/src/control_msgs
	cd $(WS) && $(CATKIN_MAKE) -DPYTHON_EXECUTABLE=/usr/bin/python3 -DPython3_EXECUTABLE=/usr/bin/python3 -DCATKIN_ENABLE_TESTING=ON \
	  -DCMAKE_BUILD_TYPE=Release $(CMAKE_ARGS) > $(WS)/catkin_make.log 2>&1 || { tail -40 $(WS)/catkin_make.log; exit 1; }
	cd $(WS) && $(CATKIN_MAKE) tests >> $(WS)/catkin_make.log 2>&1 || { tail -40 $(WS)/catkin_make.log; exit 1; }
	@echo "built: $(WS)"

# Style: black and ruff over the Python (scripts/ too: extension-less entry points), clang-format over
# the C++. `make format` applies what `make lint` checks.
PY_FILES = src test scripts/*
CXX_FILES = $(shell git ls-files '*.cpp' '*.h' 2>/dev/null || find src include test -name '*.cpp' -o -name '*.h')
lint: setup
	$(VENV)/bin/black --check -q $(PY_FILES)
	$(VENV)/bin/ruff check -q $(PY_FILES)
	$(VENV)/bin/clang-format --dry-run -Werror $(CXX_FILES)
	@echo "lint: clean"

format: setup
	$(VENV)/bin/black -q $(PY_FILES)
	$(VENV)/bin/ruff check -q --fix $(PY_FILES)
	$(VENV)/bin/clang-format -i $(CXX_FILES)

test: build
	$(RUN) python3 test/run_tests.py --ws $(WS) --results $(ROOT)/build/test-results

test-unit: build
	$(RUN) python3 test/run_tests.py --ws $(WS) --results $(ROOT)/build/test-results --only unit

test-gtest: build
	$(RUN) python3 test/run_tests.py --ws $(WS) --results $(ROOT)/build/test-results --only gtest

test-rostest: build
	$(RUN) python3 test/run_tests.py --ws $(WS) --results $(ROOT)/build/test-results --only rostest

# Whole-system tests: catkin_make install into a temporary folder and s1 with F run from that install
# space alone; no listening socket off the loopback interface with the default network settings.
test-system: build
	$(RUN) python3 test/run_tests.py --ws $(WS) --results $(ROOT)/build/test-results --only system

demo: build
	$(RUN) python3 scripts/demo --out $(OUT)/demo

# The demo with RViz on a virtual X display (Xvfb, Mesa's software OpenGL): screenshots of the RViz
# window at four moments of the run in out/demo-rviz/ (launch/demo_rviz.launch).
demo-rviz: build
	$(RUN) LIBGL_ALWAYS_SOFTWARE=1 xvfb-run -a -s "-screen 0 1280x800x24" \
	  python3 scripts/demo --rviz --out $(OUT)/demo-rviz

# The simulated world alone: both arms move; out/demo-world/scene.png and kinect.png.
demo-world: build
	$(RUN) python3 -c 'import sys; from dual_arm_htn.ros.world_demo import main; sys.exit(main(sys.argv[1:]))' --out $(OUT)/demo-world

bench-sim: build
	$(RUN) python3 -m dual_arm_htn.benchmark.sim --out $(OUT)/bench

# What the RViz markers cost the executive a step, in whole runs of the system (s1, F; RUNS of them).
bench-markers: build
	$(RUN) python3 -m dual_arm_htn.benchmark.markers --scenario s1_five_pieces --runs $(or $(RUNS),3)

bench-motion: build
	@# TRAC-IK (PyPI pytracik) is the benchmark's reference only, never needed by the tests.
	@$(VENV)/bin/python3 -c "import trac_ik" 2>/dev/null || $(VENV)/bin/pip install -q pytracik || \
	  echo "pytracik could not be installed: the TRAC-IK figures will be null"
	$(RUN) python3 -m dual_arm_htn.benchmark.motion --ws $(WS) --out $(OUT)/bench

bench-perception: build
	$(RUN) python3 -m dual_arm_htn.benchmark.perception --out $(OUT)/bench

bench-plan: build
	$(RUN) python3 -m dual_arm_htn.benchmark.plan --out $(OUT)/bench

# Where one run's wall time goes (s1 with F alone): each process's start and CPU seconds, one JSON line.
bench-startup: build
	$(RUN) python3 -m dual_arm_htn.benchmark.startup --out $(OUT)/bench/startup

# Table I as the paper ran it (SEEDS seeds) and the best order of s1: out/bench/results.jsonl,
# table1.md, table1.png; JOBS runs at once (each its own master), or on a Dask cluster.
bench: build
	$(RUN) python3 -m dual_arm_htn.benchmark.bench --out $(OUT)/bench --seeds $(SEEDS) --jobs $(JOBS) \
	  $(if $(SCHEDULER),--scheduler $(SCHEDULER))

bench-table: bench

# The soak: SOAK_RUNS (D=20,F=50) seeded random cluttered 10-piece layouts from seed 1000, JOBS at
# once: out/soak/results.jsonl, one JSON line last (runs, completed, mistakes, collisions,
# limit_violations, crashes, median_total_s). Not part of make test.
SOAK_RUNS ?= D=20,F=50
# Wall seconds before a run is stopped and counted as a crash (a 10-piece D run takes ~70 s alone).
SOAK_TIMEOUT ?= 600
soak: build
	$(RUN) python3 -m dual_arm_htn.benchmark.soak --out $(OUT)/soak --jobs $(JOBS) --runs $(SOAK_RUNS) \
	  --timeout $(SOAK_TIMEOUT)

# One Dask worker on this machine for make bench SCHEDULER=...: JOBS runs at once, each run in its
# own ROS master on loopback here. Needs this repository built here; the scheduler: dask scheduler.
bench-worker: build
	@[ -n "$(SCHEDULER)" ] || { echo "make bench-worker SCHEDULER=tcp://host:port"; exit 2; }
	$(RUN) dask worker $(SCHEDULER) --nworkers 1 --nthreads $(JOBS) --name $$(hostname)-bench

urdf: setup
	PYTHONPATH=$(ROOT)/src ROS_PACKAGE_PATH=$(ROOT) $(VENV)/bin/python3 scripts/generate_urdf

clean:
	rm -rf build out
