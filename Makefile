# gnt_slam: one-command set-up, demo and tests.
# Python: the newest supported one on PATH that runs and can make a virtualenv, or PY=...
SUPPORTED_PYTHONS := python3.13 python3.12 python3.11
PY_CHECK := import sys, venv, ensurepip; sys.exit(not (3, 11) <= sys.version_info[:2] <= (3, 13))
FOUND_PY := $(shell for p in $(SUPPORTED_PYTHONS); do \
              $$p -c '$(PY_CHECK)' >/dev/null 2>&1 && { echo $$p; break; }; done)
PY      ?= $(FOUND_PY)
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed

.PHONY: install demo test lint bench clean

install: $(STAMP)

$(STAMP): pyproject.toml
	@if ! ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0'; then \
	  if [ "$$(id -u)" = "0" ] && command -v apt-get >/dev/null; then \
	    echo "installing libusb-1.0-0 (needed by open3d)"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libusb-1.0-0 >/dev/null; \
	  else echo "warning: libusb-1.0-0 missing; install it for open3d" >&2; fi; \
	fi
	@if [ ! -x $(BIN)/python ]; then \
	  if [ -z "$(PY)" ]; then \
	    echo "error: no Python 3.11-3.13 with venv found on PATH (tried $(SUPPORTED_PYTHONS)); install one or run make PY=/path/to/python3.1x" >&2; exit 1; \
	  fi; \
	  if ! $(PY) -c '$(PY_CHECK)' >/dev/null 2>&1; then \
	    echo "error: PY=$(PY) is not a Python 3.11-3.13 with the venv module" >&2; exit 1; \
	  fi; \
	  echo "creating $(VENV) with $(PY) ($$($(PY) --version 2>&1))"; \
	  $(PY) -m venv $(VENV); \
	fi
	@echo "using $$($(BIN)/python --version 2>&1) in $(VENV)"
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[dev]'
	@touch $(STAMP)

demo: install
	$(BIN)/gnt-slam explore --world paper_corridor --strategy gnt --mapping slam --seed 0 --gif --out runs/demo
	@echo "figures: runs/demo/figures/final.png, runs/demo/figures/coverage.png, runs/demo/exploration.gif"

test: install
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -n 2 -q

lint: install
	$(BIN)/ruff check .

bench: install
	for b in benchmarks/bench_*.py; do $(BIN)/python $$b; done

clean:
	rm -rf $(VENV) runs .pytest_cache
