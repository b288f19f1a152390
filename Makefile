# The two commands the README opens with. Each creates .venv if it is missing.
PY      ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
STAMP   := $(VENV)/.installed

.PHONY: reproduce quick test fuzz bench build mutate clean-venv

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

# the property-based fuzz suite with many examples and random seeds (make test runs a
# bounded, derandomized part of it); SPEHSA_FUZZ_EXAMPLES sets the examples per FMU,
# SPEHSA_FUZZ_FMUS the builds (directories, ':'-separated): by default the Python FMUs
# (FMI 2.0) and both native builds (FMI 2.0 and FMI 3.0)
SPEHSA_FUZZ_FMUS ?= fmus:fmus/native/fmi2:fmus/native/fmi3
fuzz: $(STAMP)
	SPEHSA_FUZZ_PROFILE=fuzz SPEHSA_FUZZ_FMUS=$(SPEHSA_FUZZ_FMUS) $(VPY) -m pytest -q tests/test_fuzz.py

bench: $(STAMP)
	$(VPY) benchmarks/bench_step.py
	$(VPY) benchmarks/bench_native.py --callgrind

build: $(STAMP)
	$(VPY) -m harness build

# the physics mutation catalogue (mutation/catalogue.py); e.g. make mutate ARGS="--jobs 2 --only battery"
mutate: $(STAMP)
	$(VPY) -m mutation.run $(ARGS)

clean-venv:
	rm -rf $(VENV)
