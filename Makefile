# tdrg — `make help` lists the targets.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
TORCH  := torch==2.13.0
PORT   ?= 5000
STORE  := sqlite:///mlruns/mlflow.db

# The demo: the paper's headline comparison, TD vs RG on Grid World, quick scale, 2 trials,
# one job per core (the joblib launcher), then the report over the store. Any preset works, e.g.
# `make demo DEMO_ARGS="+experiment=td_vs_rg_cartpole experiment.trials.quick=3"`.
DEMO_ARGS ?= +experiment=td_vs_rg_gridworld experiment.trials.quick=2

# `make server`: a real MLflow tracking server (REST API + UI) on 127.0.0.1:$(PORT), artifacts
# served through it. Any SQLAlchemy URI works as the store; SERVER_STORE=$(STORE) serves the
# local store. `make postgres` starts a PostgreSQL cluster of the project's own (Debian's
# package, installed first if missing and we are root) in $(PG_DATA) on 127.0.0.1:$(PG_PORT);
# `make server SERVER_STORE=$(PG_STORE)` then serves it (psycopg2 is in .venv). docs/server.md.
SERVER_STORE     ?= sqlite:///mlruns/server.db
SERVER_ARTIFACTS ?= mlruns/server-artifacts
SERVER_HOST      ?= 127.0.0.1
SERVER_ARGS      ?=
PG_DATA          ?= $(if $(filter 0,$(shell id -u)),/var/lib/tdrg/postgres,$(HOME)/.local/share/tdrg/postgres)
PG_PORT          ?= 5433
PG_STORE         := postgresql+psycopg2://tdrg@127.0.0.1:$(PG_PORT)/tdrg

.PHONY: help install browser demo test test-fast lint format ui server report bench paper-quick paper-mid paper paper-gridworld paper-gridworld-rest confirm-quick gridworld-sensitivity beyond-quick clean postgres postgres-stop

help:  ## list the targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  make %-10s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml
	@command -v chromium >/dev/null || echo "note: no chromium; the browser tests will skip (make browser installs it)"
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet $(TORCH)   # first: a bare `torch` would pull a multi-GB CUDA build
	$(BIN)/pip install --quiet -e '.[dev,postgres]'
	touch $(STAMP)

install: $(STAMP)  ## create .venv with torch (CPU) first, then tdrg and its dev tools

browser:  ## install headless Chromium for the browser tests (Debian's package; asks for nothing else)
	@command -v chromium >/dev/null && echo "chromium is installed: $$(command -v chromium)" || \
	  { [ "$$(id -u)" = 0 ] && apt-get update -qq && apt-get install -y -qq chromium; } || \
	  echo "run as root: apt-get install chromium"

demo: $(STAMP)  ## a quick real sweep (TD vs RG, Grid World) into mlruns/, a summary, the report
	$(BIN)/python -m tdrg.train -m $(DEMO_ARGS)
	$(BIN)/python -m tdrg.summary --last-sweep
	$(BIN)/python -m tdrg.report --uri $(STORE) --out report $(REPORT_ARGS)
	@echo "Runs are in mlruns/ (SQLite store mlruns/mlflow.db); Hydra's job folders in multirun/."
	@echo "The report is report/index.html. Browse the runs with: make ui   (then open http://127.0.0.1:$(PORT))"

paper-quick: $(STAMP)  ## every paper experiment at quick scale into mlruns/ (resumable; 83 min on 2 cores)
	$(BIN)/python -m tdrg.paper --scale quick $(PAPER_ARGS)

paper-mid: $(STAMP)  ## offline Cart Pole at mid scale, where TD's loss is the paper's (56 runs, resumable; ~50 min)
	$(BIN)/python -m tdrg.paper --scale mid $(PAPER_ARGS)

gridworld-sensitivity: $(STAMP)  ## RG's Grid World bad share under 7 settings, 20 trials each (resumable; ~2.5 h)
	$(BIN)/python -m tdrg.train -m +experiment=gridworld_sensitivity $(SENSITIVITY_ARGS)

# `make paper-gridworld`: the paper's Grid World at its own scale (30000 steps, 80 trials x TD/RG)
# as the confirmatory study $(GW_STUDY) on seeds from $(GW_SEEDS), declared before its runs, its
# record in docs/results/$(GW_STUDY) (the plan, then each finished run merged into its table, to
# commit); the store lives outside the work tree, and a lost store continues from the folder.
# `device=cuda` trains the trials stacked on the GPU (--stack).
GW_STUDY   ?= gw-paper-1
GW_SEEDS   ?= 5000
GW_DIR     := docs/results/$(GW_STUDY)
STUDY_DIR  ?= $(HOME)/.local/share/tdrg/studies
STUDY_URI  := sqlite:///$(STUDY_DIR)/mlflow.db
STACK_ARGS := $(if $(filter cuda,$(device)),--stack device=cuda,$(if $(device),device=$(device),))
paper-gridworld: $(STAMP)  ## paper-scale td_vs_rg_gridworld as a declared confirmatory study (160 runs, resumable; ~6 h on 2 cores)
	mkdir -p $(STUDY_DIR)
	test -f $(GW_DIR)/plan.json || $(BIN)/python -m tdrg.report --uri $(STUDY_URI) \
	  --declare $(GW_STUDY) --scale paper --only td_vs_rg_gridworld --seed-base $(GW_SEEDS) --if-new
	$(BIN)/python -m tdrg.paper --study $(GW_STUDY) --results $(GW_DIR) tracking.uri=$(STUDY_URI) \
	  checkpoint.dir=$(STUDY_DIR)/checkpoints $(STACK_ARGS) $(PAPER_ARGS); \
	  rc=$$?; $(BIN)/python -m tdrg.report.merge --uri $(STUDY_URI) --study $(GW_STUDY) --into $(GW_DIR) && exit $$rc

# `make paper-gridworld-rest`: the other Grid World presets at paper scale as the confirmatory
# study $(GW2_STUDY), its record in docs/results/$(GW2_STUDY): declared once (the plan then goes
# into that folder, to commit), continued on any machine from what the folder holds, and each
# finished run merged into its table.
GW2_STUDY ?= gw-paper-2
GW2_SEEDS ?= 11000
GW2_DIR   := docs/results/$(GW2_STUDY)
GW2_URI   := sqlite:///$(STUDY_DIR)/$(GW2_STUDY).db
GW2_EXPERIMENTS := gridworld_gamma085,gridworld_online,rg_then_td,bsg_gridworld
paper-gridworld-rest: $(STAMP)  ## the other Grid World presets at paper scale as a study recorded in docs/results (70 runs, ~3.7 h)
	mkdir -p $(STUDY_DIR)
	test -f $(GW2_DIR)/plan.json || $(BIN)/python -m tdrg.report --uri $(GW2_URI) \
	  --declare $(GW2_STUDY) --scale paper --only $(GW2_EXPERIMENTS) --seed-base $(GW2_SEEDS) --if-new
	$(BIN)/python -m tdrg.paper --study $(GW2_STUDY) --results $(GW2_DIR) tracking.uri=$(GW2_URI) \
	  checkpoint.dir=$(STUDY_DIR)/checkpoints-$(GW2_STUDY) $(STACK_ARGS) $(PAPER_ARGS); \
	  rc=$$?; $(BIN)/python -m tdrg.report.merge --uri $(GW2_URI) --study $(GW2_STUDY) --into $(GW2_DIR) && exit $$rc

# `make confirm-quick`: every paper experiment at quick scale as the confirmatory study
# $(QC_STUDY) on fresh seeds from $(QC_SEEDS), declared before its runs, in its own store beside
# the paper-scale one; `make report STORE=$(QC_URI)` leads with its verdicts.
QC_STUDY ?= qc-2
QC_SEEDS ?= 7000
QC_URI   := sqlite:///$(STUDY_DIR)/$(QC_STUDY).db
PAPER_EXPERIMENTS := td_vs_rg_gridworld,td_vs_rg_cartpole,td_vs_rg_mountaincar,td_vs_rg_acrobot,gridworld_gamma085,gridworld_online,rg_then_td,cartpole_gamma08,cartpole_online,bsg_gridworld
confirm-quick: $(STAMP)  ## every paper experiment at quick scale as a declared confirmatory study on fresh seeds (180 runs, resumable)
	mkdir -p $(STUDY_DIR)
	$(BIN)/python -m tdrg.report --uri $(QC_URI) --declare $(QC_STUDY) --scale quick \
	  --only $(PAPER_EXPERIMENTS) --seed-base $(QC_SEEDS) --if-new
	$(BIN)/python -m tdrg.paper --study $(QC_STUDY) tracking.uri=$(QC_URI) \
	  checkpoint.dir=$(STUDY_DIR)/checkpoints-$(QC_STUDY) $(PAPER_ARGS)

BEYOND := baird baird_residual baird_mlp baird_gradient_td baird_emphatic baird_target target_network gridworld_slip
BEYOND_GW_TRIALS := 4
beyond-quick: $(STAMP)  ## the experiments beyond the paper at quick scale into mlruns/ (docs/experiments.md)
	@for e in $(BEYOND); do \
	  echo "== +experiment=$$e"; \
	  $(BIN)/python -m tdrg.train -m +experiment=$$e scale=quick train.progress=false $(BEYOND_ARGS) || exit 1; \
	done
	@echo "== +experiment=td_vs_rg_gridworld, its first $(BEYOND_GW_TRIALS) seeds (B4's deterministic panel; make paper-quick trains the rest)"
	$(BIN)/python -m tdrg.train -m +experiment=td_vs_rg_gridworld scale=quick \
	  experiment.trials.quick=$(BEYOND_GW_TRIALS) train.progress=false $(BEYOND_ARGS)

paper: $(STAMP)  ## every paper experiment at paper scale, for a GPU (prints its cost estimate first)
	$(BIN)/python -m tdrg.paper --scale paper --stack device=cuda $(PAPER_ARGS)

test: $(STAMP) lint  ## lint and format check, then the whole suite, slow tests included (one worker per core)
	$(BIN)/pytest -n auto --maxschedchunk 1 --durations=25

test-fast: $(STAMP) lint  ## lint, then the suite without the slow tests
	$(BIN)/pytest -n auto --maxschedchunk 1 -m "not slow"

lint: $(STAMP)  ## ruff lint (complexity rules included) and format check
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

format: $(STAMP)  ## apply ruff's formatting and safe fixes
	$(BIN)/ruff check --fix .
	$(BIN)/ruff format .

ui: $(STAMP)  ## serve the MLflow UI on the local store (127.0.0.1:$(PORT), one worker); prints each experiment's runs link
	@echo "Runs tables, opened on the comparison (the UI's home page is MLflow's GenAI start page):"
	@$(BIN)/python -m tdrg.report.ui --uri $(STORE) --host 127.0.0.1 --port $(PORT)
	MLFLOW_SERVER_ENABLE_JOB_EXECUTION=false $(BIN)/mlflow ui --backend-store-uri $(STORE) \
	  --host 127.0.0.1 --port $(PORT) --workers 1

server: $(STAMP)  ## an MLflow tracking server on http://$(SERVER_HOST):$(PORT) over $(SERVER_STORE) (docs/server.md)
	@mkdir -p mlruns $(SERVER_ARTIFACTS)
	@echo "Train against it with: python -m tdrg.train tracking.uri=http://127.0.0.1:$(PORT) ..."
	$(BIN)/mlflow server --backend-store-uri $(SERVER_STORE) \
	  --serve-artifacts --artifacts-destination $(SERVER_ARTIFACTS) \
	  --host $(SERVER_HOST) --port $(PORT) $(SERVER_ARGS)

postgres: $(STAMP)  ## a PostgreSQL cluster for the server in $(PG_DATA), 127.0.0.1:$(PG_PORT) (then make server SERVER_STORE=...)
	@ls /usr/lib/postgresql/*/bin/pg_ctl >/dev/null 2>&1 || command -v pg_ctl >/dev/null || \
	  { [ "$$(id -u)" = 0 ] && apt-get update -qq && apt-get install -y -qq postgresql >/dev/null; } || \
	  { echo "PostgreSQL is not installed: apt-get install postgresql (as root)"; exit 2; }
	$(BIN)/python -m tdrg.tracking postgres start --data $(PG_DATA) --port $(PG_PORT)
	@echo "Serve it: make server SERVER_STORE=$(PG_STORE)"

postgres-stop: $(STAMP)  ## stop the cluster make postgres started (its data stays in $(PG_DATA))
	$(BIN)/python -m tdrg.tracking postgres stop --data $(PG_DATA) --port $(PG_PORT)

REPORT_ARGS ?=
report: $(STAMP)  ## the paper's figures and a verdict per claim from the store: report/index.html
	$(BIN)/python -m tdrg.report --uri $(STORE) --out report $(REPORT_ARGS)

bench: $(STAMP)  ## speed and overhead tables (benchmarks/; the three 16-trial sweeps take most of it)
	$(BIN)/python benchmarks/train_speed.py
	$(BIN)/python benchmarks/eval_overhead.py
	$(BIN)/python benchmarks/fixed_cost.py

clean:  ## remove the venv and caches (keeps mlruns/ and multirun/: your results)
	rm -rf $(VENV) .pytest_cache .ruff_cache *.egg-info
