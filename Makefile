# Fresh machine: `make test` or `make bench` sets up .venv and runs.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
PIP := $(BIN)/pip install -c constraints.txt

.PHONY: install test bench tables tables-extended study lint clean

install: $(STAMP)

$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(PIP) -q torch==2.13.0
	$(PIP) -q -e ".[ray,dev]"
	touch $(STAMP)

test: install
	$(BIN)/python -m pytest -q tests

# Prints Table II; writes only the (git-ignored) store, so a clone's `git status` stays clean.
bench: install
	$(BIN)/rider-bench run --world marsh
	$(BIN)/rider-bench table --world marsh --paper

# The full paper protocol: both worlds, every planner, 5 trials, 2 workers, one pool of trials.
# --act-timeout 10: a shared, loaded machine can stretch one act() past the 2 s default.
PROTOCOL_PLANNERS := mppi-s,mppi-g,tral,ecgm,rider,rider-mean,rider-select,sb3-ppo,pursuit
tables: install
	$(BIN)/rider-bench run --world urban,marsh --planners $(PROTOCOL_PLANNERS) --workers 2 --act-timeout 10
	$(BIN)/rider-bench table --paper --format md --out results/tables
	$(BIN)/rider-bench plot trajectories --world urban
	$(BIN)/rider-bench plot trajectories --world marsh

# The extended protocol: the same planners on 4 generated eval worlds per world (variant 0 is the
# paper's, so `make tables`' trials are reused), 5 trials each: N = 20 per planner and world.
# Writes results/tables/table_extended.{md,tex,csv}: per world and pooled, 95% intervals, Fisher vs RIDER.
EXTENDED_VARIANTS := 4
tables-extended: install
	$(BIN)/rider-bench run --world urban,marsh --planners $(PROTOCOL_PLANNERS) --variants $(EXTENDED_VARIANTS) \
		--workers 2 --act-timeout 10
	$(BIN)/rider-bench table --variants $(EXTENDED_VARIANTS) --compare rider --format md --out results/tables

study: install
	$(BIN)/rider-bench study obs-rate --world urban --planners $(PROTOCOL_PLANNERS) --workers 2 --act-timeout 10 \
		--out results/tables --figures results/figures
	$(BIN)/rider-bench study obs-rate --world marsh --planners $(PROTOCOL_PLANNERS) --workers 2 --act-timeout 10 \
		--out results/tables --figures results/figures

lint: install
	$(BIN)/ruff check .

clean:
	rm -rf $(VENV) build *.egg-info
