# mjpath: `make test` and `make demo` work on a fresh machine (Python 3.11).
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed

.PHONY: setup browser test test-slow demo bench lint clean

setup: $(STAMP)

# torch is pinned and installed first: that wheel is a CPU build on local disk,
# whereas an unpinned `torch` requirement would pull a multi-GB CUDA build.
$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q torch==2.13.0
	$(BIN)/pip install -q -e '.[dev]'
	touch $(STAMP)

# tests/test_report.py opens the demo's index.html in Debian's headless Chromium and
# skips those checks (saying why) without one. apt-get needs root; CI machines start bare.
browser:
	@command -v chromium >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium) \
	      || echo "make browser: chromium not installed; the report's browser tests will skip" >&2; \
	  else \
	    echo "make browser: no chromium, and no root apt-get to install it; the report's browser tests will skip" >&2; \
	  fi; }

# loadgroup: tests marked xdist_group("ray") share one worker, so one local Ray serves them
test: setup
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(BIN)/python -m pytest -q -n 2 --dist loadgroup

test-slow: setup
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(BIN)/python -m pytest -q -m slow

demo: setup
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(BIN)/python scripts/demo.py

bench: setup
	$(BIN)/mjpath bench all

lint: setup
	$(BIN)/ruff check . && $(BIN)/ruff format --check .

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
