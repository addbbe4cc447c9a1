# The two commands: `make demo` (the main job) and `make test`.
# Both set up everything on a fresh machine: a virtual environment with the
# pinned dependencies, then the colcon workspace.  Re-runs skip what is done.

SHELL := /bin/bash
PYTHON ?= python3
VENV := $(CURDIR)/.venv
STAMP := $(VENV)/.installed-$(shell cat requirements.txt constraints.txt | md5sum | cut -c1-12)
WS := $(CURDIR)/ros_ws
# The environment has one home, env.sh: the venv as the ROS prefix, the
# workspace overlay on top of it, both packages' executables on PATH.
ROS_ENV := source $(CURDIR)/env.sh

# `ros2 run chain_drive X` runs $(LIB)/X; there is no ros2 CLI on these machines.
LIB := $(WS)/install/chain_drive/lib/chain_drive
MS_LIB := $(WS)/install/motorcycle_sim/lib/motorcycle_sim

.PHONY: all setup build test lint demo run bench bags params sweep fmu clean

all: test

setup: $(STAMP)

$(STAMP): requirements.txt constraints.txt
	test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet --disable-pip-version-check pip==24.3.1
	$(VENV)/bin/python -m pip install --quiet --disable-pip-version-check -r requirements.txt -c constraints.txt
	rm -f $(VENV)/.installed-*
	touch $@

build: $(STAMP)
	@cd $(WS) && source $(VENV)/bin/activate && export AMENT_PREFIX_PATH=$(VENV) && \
	  colcon --log-base log build --base-paths src --build-base build --install-base install \
	    > $(WS)/log/last_build.txt 2>&1 \
	  || { cat $(WS)/log/last_build.txt; exit 1; }

$(WS)/log:
	mkdir -p $@

build: | $(WS)/log

lint: $(STAMP)
	$(VENV)/bin/ruff check chain_model_py ros_ws/src/chain_drive ros_ws/src/motorcycle_sim test
	$(VENV)/bin/ruff format --check chain_model_py ros_ws/src/chain_drive ros_ws/src/motorcycle_sim test
	$(VENV)/bin/mypy

test: build lint
	$(ROS_ENV) && python -m pytest

demo: build
	$(ROS_ENV) && chain-model cases && echo && $(LIB)/chain-drive-demo && echo && $(MS_LIB)/motorcycle-demo

# `make run ARGS='--ros-args -p sprocket_set:=15-36'`: the node in the
# foreground until Ctrl-C (make then says one line, "Interrupt").
run: build
	@$(ROS_ENV) && exec chain_drive_node $(ARGS)

bags: build
	$(ROS_ENV) && $(LIB)/chain-bag generate --out bags && $(MS_LIB)/motorcycle-bag generate --out bags

params: build
	$(ROS_ENV) && chain-model params -o params/chain_drive.yaml

bench: build
	$(ROS_ENV) && python -m test.bench.bench_all

# `make sweep`: 20 sprocket pairs x 3 rides on a LocalCluster of this
# machine's cores; `make sweep ARGS='--scheduler tcp://host:8786'` for a cluster.
sweep: build
	@mkdir -p out
	$(ROS_ENV) && $(MS_LIB)/motorcycle-sweep --driving 15-19 --driven 40-43 --rides drag sprint launch -o out/sweep.csv $(ARGS)

# `make fmu ARGS='--mode coupled'`: the FMI 2.0 co-simulation FMU (docs/fmu.md).
fmu: build
	@mkdir -p out
	$(ROS_ENV) && chain-model fmu -o out/chain_drive.fmu $(ARGS)

clean:
	rm -rf $(WS)/build $(WS)/install $(WS)/log out .pytest_cache .mypy_cache .ruff_cache .hypothesis
