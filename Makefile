# The two commands the README opens with. Each creates .venv if it is missing.
PY      ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
STAMP   := $(VENV)/.installed

.PHONY: reproduce quick test bench build mutate clean-venv

$(STAMP): pyproject.toml
	@test -x $(VPY) || $(PY) -m venv $(VENV)
	$(VPY) -m pip install -q --upgrade pip
	$(VPY) -m pip install -q -e '.[test]'
	@touch $(STAMP)

reproduce: $(STAMP)
	$(VPY) -m harness reproduce

quick: $(STAMP)
	$(VPY) -m harness reproduce --quick

test: $(STAMP)
	$(VPY) -m pytest -q

bench: $(STAMP)
	$(VPY) benchmarks/bench_step.py

build: $(STAMP)
	$(VPY) -m harness build

# the physics mutation catalogue (mutation/catalogue.py); e.g. make mutate ARGS="--jobs 2 --only battery"
mutate: $(STAMP)
	$(VPY) -m mutation.run $(ARGS)

clean-venv:
	rm -rf $(VENV)
