# Two commands for a fresh machine: `make demo` and `make test`. Both build .venv first.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
PACKAGES := $(sort $(wildcard src/vs_*))
DEMO_OUT ?= demo_out
# DDS stays on this host unless the user says otherwise.
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST

.PHONY: all setup demo test lint bench clean

all: demo

setup: $(STAMP)

$(STAMP): requirements.txt $(addsuffix /setup.py,$(PACKAGES))
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info[:2] == (3, 11) else "Python 3.11 is required (the ROS 2 Jazzy wheels are built for it); set PYTHON=/path/to/python3.11")'
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -r requirements.txt
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation $(addprefix -e ,$(PACKAGES))
	@# setup.cfg puts console scripts in lib/<package>/ (the layout `ros2 run` uses); put them on PATH too.
	@for exe in $(VENV)/lib/vs_*/*; do ln -sf "$$(realpath $$exe)" $(BIN)/; done
	@# Headless Chromium renders the HTML report in the tests (Debian package `chromium`).
	@command -v chromium >/dev/null || { echo "installing chromium (apt) for the report test"; \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq chromium >/dev/null; }
	@touch $(STAMP)

demo: $(STAMP)
	$(BIN)/vs demo --out $(DEMO_OUT)

lint: $(STAMP)
	$(BIN)/ruff check src test

test: $(STAMP) lint
	$(BIN)/python -m pytest -q src test

bench: $(STAMP)
	$(BIN)/python -m vs_bringup.bench

clean:
	rm -rf $(VENV) $(DEMO_OUT) build install log .pytest_cache
