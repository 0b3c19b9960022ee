# kickverify: `make test` and `make report` are the whole set-up on a fresh machine.
# Each (re)creates .venv when it is missing or older than pyproject.toml, installs the package
# (which compiles the Pinocchio->CasADi bridge) with what its tests need, then runs.

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.kickverify-installed
BRIDGE := CMakeLists.txt $(wildcard kickverify/ocp/bridge/*.cpp kickverify/ocp/bridge/*.hpp kickverify/ocp/bridge/*.h)
PYTEST_ARGS ?=
# The suite runs on TEST_WORKERS processes (pytest-xdist), each test file whole on one of them (its
# module fixtures built once); TEST_WORKERS=0 runs it in this process.
TEST_WORKERS ?= 2

.PHONY: test test-slow test-all report install clean bench bench-crocoddyl

install: $(STAMP)

$(VENV)/.created: pyproject.toml
	rm -rf $(VENV)
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	touch $@

# Debian packages the tests need: libosmesa6 (MuJoCo's offscreen renderer without a GPU or a
# display) and chromium (the report is opened in a headless browser). Installed once, with apt.
SYSDEPS := libosmesa6 chromium
$(VENV)/.sysdeps:
	@missing=$$(for p in $(SYSDEPS); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages: $$missing"; \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  $$SUDO apt-get update -q && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -q $$missing \
	    || { echo "error: could not install $$missing with apt-get; install them and rerun"; exit 1; }; \
	fi
	mkdir -p $(VENV) && touch $@

$(STAMP): $(VENV)/.created $(VENV)/.sysdeps $(BRIDGE)
	@echo "installing kickverify and its test dependencies into $(VENV) (compiles the bridge: a few minutes)"
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@

# `make test`: every test but those marked `slow` (whole-chain replays, 3-D and G1 solves, the
# in-walk goldens, the directed designs' property test: about 20 of the suite's 30 CPU minutes), so that a fresh clone installs and tests
# in under 15 minutes on two cores. `make test-slow` runs the slow ones, `make test-all` all of
# them; CI (.ci/run) runs `make test` and then `make test-slow`, so every test runs there.
PYTEST := $(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadfile --durations=15

test: $(STAMP)
	$(PYTEST) -m "not slow" $(PYTEST_ARGS)

test-slow: $(STAMP)
	$(PYTEST) -m slow $(PYTEST_ARGS)

test-all: $(STAMP)
	$(PYTEST) $(PYTEST_ARGS)

report: $(STAMP)
	$(BIN)/kickverify report --out report

bench: $(STAMP)
	for b in bench/bench_analytic.py bench/bench_ocp.py bench/bench_replay.py bench/bench_report.py bench/bench_upper_bound.py bench/bench_any_ball.py; do \
	  echo "== $$b"; $(BIN)/python $$b || exit 1; done

# The peer benchmark: Crocoddyl 3.2.1 needs pin 4.0.0 (its binary's Pinocchio), so it gets a venv
# of its own (bench/README.md).
CROC_VENV := .venv-crocoddyl
$(CROC_VENV)/.installed:
	$(PYTHON) -m venv $(CROC_VENV)
	$(CROC_VENV)/bin/python -m pip install --quiet pin==4.0.0 crocoddyl==3.2.1
	touch $@

bench-crocoddyl: $(STAMP) $(CROC_VENV)/.installed
	$(BIN)/python bench/bench_crocoddyl.py --crocoddyl-python $(CROC_VENV)/bin/python --runs 5

clean:
	rm -rf $(VENV) $(CROC_VENV) build report
