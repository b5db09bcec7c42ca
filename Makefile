# Two commands for a fresh machine: `make demo` and `make test`. Both build .venv first.
# The first Python 3.11 to 3.13 on PATH (the ROS 2 Jazzy wheels are built for those; a pyenv shim
# that refuses to run is skipped); PYTHON=/path/to/python overrides.
PYTHON ?= $(shell for p in python3.11 python3.12 python3.13 python3; do \
  command -v $$p >/dev/null 2>&1 && $$p -c 'import sys; sys.exit(not (3, 11) <= sys.version_info[:2] <= (3, 13))' >/dev/null 2>&1 \
  && { command -v $$p; break; }; done)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
PACKAGES := $(sort $(wildcard src/vs_*))
DEMO_OUT ?= demo_out
# DDS stays on this host unless the user says otherwise.
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST

.PHONY: all setup demo test lint typecheck bench soak clean browser smoke

all: demo

setup: $(STAMP)

$(STAMP): requirements.txt $(addsuffix /setup.py,$(PACKAGES))
	@[ -n "$(PYTHON)" ] || { echo "no Python 3.11, 3.12 or 3.13 found on PATH: install one, or set PYTHON=/path/to/python3.12"; exit 1; }
	@$(PYTHON) -c 'import sys; sys.exit(0 if (3, 11) <= sys.version_info[:2] <= (3, 13) else "Python 3.11 to 3.13 is required (the ROS 2 Jazzy wheels are built for them), got %d.%d: set PYTHON=/path/to/python3.12" % sys.version_info[:2])'
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -r requirements.txt
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation $(addprefix -e ,$(PACKAGES))
	@# setup.cfg puts console scripts in lib/<package>/ (the layout `ros2 run` uses); put them on PATH too.
	@for exe in $(VENV)/lib/vs_*/*; do ln -sf "$$(realpath $$exe)" $(BIN)/; done
	@touch $(STAMP)

demo: $(STAMP)
	$(BIN)/vs demo --out $(DEMO_OUT)

lint: $(STAMP)
	$(BIN)/ruff check src test bench

# mypy as pyproject.toml's [tool.mypy] sets it (strict on the pure modules; cache in
# .mypy_cache): the packages, test/ and conftest.py, then each package's tests on their own
# (their modules are test.<file>, and two packages may have a test file of one name).
typecheck: $(STAMP)
	$(BIN)/python -m mypy
	@status=0; for t in src/vs_*/test; do \
	  $(BIN)/python -m mypy $$t/*.py || status=1; done; exit $$status

# Headless Chromium renders the HTML report in one test (only `make test` needs it, never the
# demo): found on PATH under its usual names or as $CHROMIUM; installed through apt only where
# apt exists and we are root or may sudo without a password; otherwise one line says how.
BROWSERS := chromium chromium-browser google-chrome google-chrome-stable
browser:
	@b="$${CHROMIUM:-}"; [ -n "$$b" ] && [ -x "$$b" ] && exit 0; \
	for n in $(BROWSERS); do command -v $$n >/dev/null 2>&1 && exit 0; done; \
	if command -v apt-get >/dev/null 2>&1 && { [ "$$(id -u)" = 0 ] || sudo -n true 2>/dev/null; }; then \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo "sudo -n" ); echo "installing chromium (apt) for the report test"; \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq chromium >/dev/null; \
	else \
	  echo "make test needs a headless Chromium for the report test: install it (apt install chromium, dnf install chromium, brew install --cask chromium) or set CHROMIUM=/path/to/chromium"; exit 1; \
	fi

test: $(STAMP) lint typecheck browser
	$(BIN)/python -m pytest -q src test

# A smoke run on another Python (CI runs it on 3.12 and 3.13 beside the full suite on the
# default one): `make smoke PYTHON=/path/to/python3.13 VENV=.venv-3.13`. Set-up, a lockstep
# servo run with a bag, an identification with a bag, `vs analyze compare` on it.
smoke: $(STAMP)
	@d=$$(mktemp -d) && export ROS_DOMAIN_ID=$$(( $$$$ % 50 + 160 )) && \
	$(BIN)/vs launch servo --sim --clock lockstep --fs 100 --duration 1.2 --record $$d/servo && \
	$(BIN)/vs launch ident --sim --clock lockstep --set ident.frequencies=4 --record $$d/ident && \
	$(BIN)/vs analyze compare $$d/ident --model paper && rm -rf $$d && \
	echo "smoke passed on $$($(BIN)/python --version)"

bench: $(STAMP)
	$(BIN)/python -m bench

# 10 minutes of the live servo at 500 frames/s with recording, then 10 of a multisine
# identification: memory, latency drift, frames without a drive, the bag's completeness
# (not part of `make test`; SOAK_MINUTES=2 for a shorter look).
SOAK_MINUTES ?= 10
soak: $(STAMP)
	$(BIN)/python -m bench.soak --minutes $(SOAK_MINUTES)

# src/*/build: the copies setuptools leaves beside each package when it is installed
clean:
	rm -rf $(VENV) .venv-3.* $(DEMO_OUT) build install log .pytest_cache .mypy_cache src/*/build
