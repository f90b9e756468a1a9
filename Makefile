# mjpath: `make test` and `make demo` work on a fresh machine (Python 3.11).
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
LOCK    := requirements.lock
# how the locks are made (by make upgrade): every package of the default and dev extras,
# the build backend too, hashed; no index or find-links written in (pip's config says)
COMPILE := $(BIN)/pip-compile -q --generate-hashes --allow-unsafe --strip-extras \
           --no-emit-find-links --no-emit-index-url --no-emit-trusted-host

.PHONY: setup setup-bench upgrade browser test test-slow demo bench lint clean

setup: $(STAMP)

# Exactly the lock, every file checked against its hash, then mjpath itself with no
# dependency resolution (--no-build-isolation: the locked setuptools builds it).
# The installer is uv (itself hash-locked in requirements-uv.lock), reading pip's
# configured sources (scripts/pip_sources.py); `make setup INSTALLER=pip` installs the
# same lock with pip alone, ~4x slower. The lock's torch is 2.13.0+cpu: it comes from a
# configured find-links or an index of CPU wheels (PIP_EXTRA_INDEX_URL=https://download.pytorch.org/whl/cpu).
# No --compile-bytecode: Python writes each .pyc on first import, and uv's compiling all of
# site-packages added 17 s to setup (2026-12-24, 2 cores). Where PYTHONDONTWRITEBYTECODE is set,
# as on our CI machines, every process compiles torch's sources again (importing
# learning.pqn.train 4.6 s against 2.2 s compiled), and make test gained only 7 s from it
# (4 min 8 s against 4 min 1 s, one pair of runs): setup would cost more than it saves.
INSTALLER ?= uv
$(STAMP): $(LOCK) requirements-uv.lock pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
ifeq ($(INSTALLER),uv)
	$(BIN)/pip install -q --require-hashes -r requirements-uv.lock
	$(BIN)/uv pip install -q --python $(BIN)/python $$($(BIN)/python scripts/pip_sources.py) \
	  --require-hashes -r $(LOCK)
	$(BIN)/uv pip install -q --python $(BIN)/python --no-deps --no-build-isolation -e .
else
	$(BIN)/pip install -q --require-hashes -r $(LOCK)
	$(BIN)/pip install -q --no-deps --no-build-isolation -e .
endif
	touch $(STAMP)

# The peers of `mjpath bench dqn` and `mjpath bench time_to_99` (the `bench` extra: SB3, SBX
# and JAX), never in `make setup`: their own hashed lock, made like the main one and held to its
# versions (-c), installed by uv on top of the main lock.
BENCH_LOCK := requirements-bench.lock
setup-bench: $(VENV)/.installed-bench
$(VENV)/.installed-bench: $(STAMP) $(BENCH_LOCK)
	$(BIN)/uv pip install -q --python $(BIN)/python $$($(BIN)/python scripts/pip_sources.py) \
	  --require-hashes -r $(BENCH_LOCK)
	touch $@

# Re-resolve the lock to the newest versions pyproject's ranges allow (MuJoCo is pinned
# there: moving it is an edit to pyproject first), install it, rerun the goldens and the
# lock test, and print what moved: packages, then the headline numbers before vs after.
UPG := $(VENV)/upgrade
upgrade: setup
	rm -rf $(UPG) && mkdir -p $(UPG) && cp $(LOCK) $(UPG)/before.lock
	$(BIN)/python scripts/upgrade_check.py headline $(UPG)/before
	$(COMPILE) --extra dev --all-build-deps --upgrade -o $(LOCK) pyproject.toml
	$(COMPILE) -o requirements-uv.lock requirements-uv.in  # uv moves by editing its .in
	$(COMPILE) --extra bench -c $(LOCK) --upgrade -o $(BENCH_LOCK) pyproject.toml
	rm -f $(STAMP) && $(MAKE) setup
	status=0; \
	$(BIN)/python -m pytest -q -p no:cacheprovider tests/test_lock.py tests/test_movingai.py \
	  || status=1; \
	$(BIN)/python -m pytest -q -p no:cacheprovider -k golden tests/test_replay.py \
	  tests/test_arm_replay.py tests/test_replay_quadrotor.py || status=1; \
	$(BIN)/python scripts/upgrade_check.py headline $(UPG)/after || status=1; \
	$(BIN)/python scripts/upgrade_check.py lock-diff $(UPG)/before.lock $(LOCK); \
	$(BIN)/python scripts/upgrade_check.py compare $(UPG)/before $(UPG)/after || status=1; \
	exit $$status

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
