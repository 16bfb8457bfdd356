# Build, setup and run targets. `make demo` and `make test` are the two commands
# a new user needs; both set everything up first (venv + pinned wheels + colcon build).
#
#   make setup   .venv (Python 3.11) with requirements.txt, then colcon build of ros2_ws
#   make demo    setup, then a summary of config/machines and the twin demo (writes out/)
#   make test    setup, then the whole pytest suite
#   make lint    ruff check .
#   make fuzz    setup, then the long property-based run (10 000 mutated machines) and the
#                50-stop shutdown test of every node (FUZZ_MINUTES bounds the machine run)
#   make bench   setup, then every benchmarks/*.py
#   make paper   setup, then the paper's numerical example report in docs/paper/
#   make demo-paper  setup, then the twin demo on the paper's motor (writes out/paper_demo)
#   make clean   remove build/ install/ log/ and caches (keeps .venv)
#   make distclean  clean, and remove .venv too
#
# A second `make setup` with nothing changed only checks two stamp files.

SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
.DEFAULT_GOAL := help
MAKEFLAGS += --no-builtin-rules
.DELETE_ON_ERROR:

# Keep DDS on this host, on the wire too: the Fast DDS profile binds every socket to
# 127.0.0.1 (README "Network: loopback by default"). rmw_fastrtps applies a profile as
# written only with the SYSTEM_DEFAULT range; its LOCALHOST range adds a UDP transport on
# every interface. Without the profile file, refuse to run rather than multicast.
DDS_PROFILE := $(CURDIR)/config/dds/fastdds_loopback.xml
$(if $(wildcard $(DDS_PROFILE)),,$(error $(DDS_PROFILE) is missing))
export FASTRTPS_DEFAULT_PROFILES_FILE := $(DDS_PROFILE)
export FASTDDS_DEFAULT_PROFILES_FILE := $(DDS_PROFILE)
export ROS_AUTOMATIC_DISCOVERY_RANGE := SYSTEM_DEFAULT

# The state matrices here are small (tens to hundreds of states) and the machine has two
# cores shared with the node processes of the integration tests: threaded BLAS only adds
# contention (measured: 38 s against 8 s for the validation tests under load).
export OPENBLAS_NUM_THREADS ?= 1
export OMP_NUM_THREADS ?= 1

VENV    := .venv
PY      := $(VENV)/bin/python
PIP     := $(PY) -m pip --disable-pip-version-check
COLCON  := $(VENV)/bin/colcon
PKGS    := amb_model amb_controller amb_analysis amb_bringup
SRC_DIR := ros2_ws/src

# The packages are importable from source, the same way pytest sees them
# (pyproject.toml `pythonpath`); absolute so node processes started from
# another working directory find them too.
PKG_PYTHONPATH := $(subst $(eval) ,:,$(foreach p,$(PKGS),$(CURDIR)/$(SRC_DIR)/$(p)))
export PYTHONPATH := $(PKG_PYTHONPATH)$(if $(PYTHONPATH),:$(PYTHONPATH))

# Interpreter for a new venv: python3.11, else python3 if that is 3.11.
PYTHON ?= $(shell if command -v python3.11 >/dev/null 2>&1; then command -v python3.11; \
  elif python3 -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' 2>/dev/null; \
  then command -v python3; fi)

# Everything the colcon build reads. With --symlink-install the installed
# packages point at the sources, but a new module or entry point still wants a
# rebuild, so any change under the packages re-runs colcon (a few seconds).
PKG_FILES := $(shell find $(SRC_DIR) -type f \( -name package.xml -o -name setup.py \
  -o -name setup.cfg -o -name '*.py' -o -path '*/resource/*' \) \
  -not -path '*/__pycache__/*' -not -path '*.egg-info/*' 2>/dev/null)

.PHONY: help setup venv build demo test lint fuzz bench clean distclean
.PHONY: paper demo-paper

help:
	@sed -n 's/^#   //p' $(firstword $(MAKEFILE_LIST))

setup: $(VENV)/.stamp install/.stamp

venv: $(VENV)/.stamp

build: install/.stamp

$(VENV)/.stamp: requirements.txt
	@rm -f $@
	@if [ -z "$(PYTHON)" ]; then \
	  echo "error: Python 3.11 not found (need python3.11, or python3 being 3.11)" >&2; exit 1; fi
	@if ! $(PY) -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' 2>/dev/null; then \
	  echo "creating $(VENV) with $(PYTHON)"; rm -rf $(VENV); "$(PYTHON)" -m venv $(VENV); fi
	$(PIP) install -q -r requirements.txt
	@# The rerun viewer/CLI collects usage analytics unless told not to (written
	@# once to the user's rerun config; the RERUN_ANALYTICS variable does not do it).
	@if [ -x $(VENV)/bin/rerun ]; then $(VENV)/bin/rerun analytics disable >/dev/null 2>&1 || true; fi
	@# The venv's Python sees the four packages from source, so `.venv/bin/python -m
	@# amb_analysis ...` works outside make too (no PYTHONPATH, no sourcing needed).
	@printf '%s\n' $(foreach p,$(PKGS),$(CURDIR)/$(SRC_DIR)/$(p)) \
	  > "$$($(PY) -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')/amb_packages.pth"
	@touch $@

install/.stamp: $(VENV)/.stamp $(PKG_FILES)
	@rm -f $@
	$(COLCON) --log-base log build --base-paths $(SRC_DIR) --build-base build \
	  --install-base install --symlink-install --event-handlers console_cohesion- summary+
	@# A package.xml that fails validation is silently built as plain Python: refuse that.
	@for p in $(PKGS); do \
	  grep -q "Building ROS package in '[^']*/$$p' with build type 'ament_python'" \
	    log/latest_build/logger_all.log \
	    || { echo "error: colcon did not build $$p as ament_python (see log/latest_build)" >&2; exit 1; }; \
	  test -e install/$$p/share/ament_index/resource_index/packages/$$p \
	    || { echo "error: install/$$p lacks its ament index marker" >&2; exit 1; }; \
	done
	@touch $@

demo: setup
	$(PY) -m amb_analysis.demo config/machines
	$(PY) -m amb_bringup.twin_demo config/machines/rig_two_bearing.yaml --out out
	$(PY) -m amb_bringup.realtime_run examples/rig_1khz_sprung.yaml --seconds 10 --out out/realtime

# The paper's motor through the nodes (20 000 samples at the 100 us period it picks).
demo-paper: setup
	$(PY) -m amb_bringup.twin_demo config/machines/five_axis_motor.yaml --out out/paper_demo \
	  --steps 20000

test: setup
	$(PY) -m pytest -q

lint: $(VENV)/.stamp
	$(VENV)/bin/ruff check .

# Long runs of what `make test` samples: every exception but MachineError from a loaded
# machine is a defect (hypothesis prints the machine that raised it), and every node must
# exit 0 on SIGINT at any moment.
FUZZ_MINUTES ?= 30
fuzz: setup
	@mkdir -p out && rm -f out/fuzz_tally.txt
	HYPOTHESIS_PROFILE=fuzz AMB_FUZZ_TALLY=out/fuzz_tally.txt timeout $$(( $(FUZZ_MINUTES) * 60 )) \
	  $(PY) -m pytest -q -p no:cacheprovider --hypothesis-show-statistics \
	  tests/unit/test_machine_fuzz.py || test $$? -eq 124
	@echo "fuzz: $$(wc -l < out/fuzz_tally.txt) machines, $$(grep -c '^loaded' out/fuzz_tally.txt) loaded," \
	  "$$(grep -c '^DEFECT' out/fuzz_tally.txt || true) defects (out/fuzz_tally.txt)"
	AMB_SHUTDOWN_STOPS=50 $(PY) -m pytest -q -p no:cacheprovider tests/integration/test_clean_shutdown.py

bench: setup
	@shopt -s nullglob; files=(benchmarks/*.py); \
	if [ $${#files[@]} -eq 0 ]; then echo "no benchmarks in benchmarks/"; exit 0; fi; \
	for f in "$${files[@]}"; do echo "== $$f"; $(PY) "$$f"; done

paper: setup
	$(PY) tools/paper_report.py

clean:
	rm -rf build install log out .pytest_cache .ruff_cache
	find . -path ./$(VENV) -prune -o \( -name __pycache__ -o -name '*.egg-info' \) -type d -print0 \
	  | xargs -0 rm -rf

distclean: clean
	rm -rf $(VENV)
