# Set-up and everyday commands. Each target creates the virtual environment it needs.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin

.PHONY: demo test bench accuracy observability clean clean-cache

$(BIN)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test,bench,plots]'
	touch $@

## The embedded default: daemon and bench simulator on a virtual CAN bus, estimate vs truth.
demo: $(BIN)/.installed
	$(BIN)/mu-can demo

## Run the test suite.
test: $(BIN)/.installed
	$(BIN)/pytest -q

## Run the speed and memory benchmarks (ratios against peers in the same process).
bench: $(BIN)/.installed
	$(BIN)/python -m benchmarks.estimator_step
	$(BIN)/python -m benchmarks.log_reader
	$(BIN)/python -m benchmarks.replay_speed
	$(BIN)/python -m benchmarks.simulator_speed
	$(BIN)/python -m benchmarks.loop_timing
	$(BIN)/python -m benchmarks.loop_timing --rates 100 --other-ids 154
	$(BIN)/python -m benchmarks.soak
	$(BIN)/python -m benchmarks.startup

## The accuracy benchmark: every scenario x scaling x filter x tyre form, scored against truth;
## then the honesty benchmark: the spec-sheet config over tyres x vehicles x sensors x roads.
accuracy: $(BIN)/.installed
	$(BIN)/python -m benchmarks.accuracy --jobs 2
	$(BIN)/python -m benchmarks.honesty --jobs 2

## What the drives let any estimator know: the Cramer-Rao bound beside the filter's std.
observability: $(BIN)/.installed
	$(BIN)/python -m benchmarks.observability --jobs 2

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .hypothesis

## Drop numba's compiled-kernel cache (after editing a kernel that other kernels call).
clean-cache:
	find mu_can -name '*.nbi' -delete -o -name '*.nbc' -delete
