# Every target creates the virtual environment and installs the project on first use.
VENV ?= .venv
PY := $(VENV)/bin/python
PIGI := $(VENV)/bin/pigi
STAMP := $(VENV)/.installed-stamp

.PHONY: demo test test-slow lint format bench datasets model results clean

$(STAMP): pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

demo: $(STAMP)
	$(PIGI) generate-problem --problem-set table-to-fridge --seed 100001 --out build/demo/problem.json
	$(PIGI) plan build/demo/problem.json --planner pigi --model models/fridges.pt --out build/demo/solution.json
	$(PIGI) validate build/demo/solution.json
	$(PIGI) stack-demo --workers 2 --seeds 100001,100002

# Test processes (pytest-xdist); each builds the session fixtures it needs once.
TEST_WORKERS ?= 2

test: $(STAMP)
	$(PY) -m pytest -q -m "not slow" -n $(TEST_WORKERS)

test-slow: $(STAMP)
	$(PY) -m pytest -q -m slow

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

format: $(STAMP)
	$(VENV)/bin/ruff check --fix .
	$(VENV)/bin/ruff format .

bench: $(STAMP)
	$(PY) bench/task_planning.py --out bench/results/task_planning.json
	$(PY) bench/planning_baseline.py --seeds 20 --out bench/results/planning_baseline.json
	$(PY) bench/failed_steps.py --out bench/results/failed_steps.json
	$(PY) bench/render.py
	$(PY) bench/scoring.py --model models/fridges.pt
	$(PY) bench/planner_service.py --seeds 0:24 --max-seconds 60

# The clean-label datasets (docs/datasets.md; hours here, resumable: rerun to go on). The
# second pass labels again the seeds whose 120 s cap ran out on a loaded machine; the third
# refines once more the plans RECHECK_MODEL ranks first in each problem (about 15 minutes
# per set); the fourth, the first 10 plans RECHECK2_MODEL ranks (15-30 minutes per set);
# the fifth, every negative whose refinement gave up with draws unspent, by the refiner
# before Budget.first_action_draws (`--unspent`).
# The committed sets hold seeds 0-599 of each set (the paper's 600), rechecked by the
# models shipped at 3af7545 (fridges.pt@ab2a5db7b2d9) and f47e523 (fridges.pt@fb3414324d84):
# a pass's name is its model's digest and seed, so a rerun goes on with the same pass.
T2F_SEEDS ?= 600
F2F_SEEDS ?= 600
RECHECK_MODEL ?= build/recheck/fridges.pt
RECHECK2_MODEL ?= build/recheck2/fridges.pt
build/recheck/fridges.pt:
	mkdir -p $(@D) && git show 3af7545:models/fridges.pt > $@
build/recheck2/fridges.pt:
	mkdir -p $(@D) && git show f47e523:models/fridges.pt > $@
datasets: $(STAMP) $(RECHECK_MODEL) $(RECHECK2_MODEL)
	for spec in table-to-fridge:$(T2F_SEEDS) fridge-to-fridge:$(F2F_SEEDS); do \
	  set=$${spec%%:*}; n=$${spec##*:}; \
	  $(PIGI) generate --problem-set $$set --n $$n --seeds 0: --workers 2 --labels refined --problem-seconds 120 --out data/$$set && \
	  $(PIGI) generate --problem-set $$set --n $$n --seeds 0: --workers 2 --labels refined --problem-seconds 120 --out data/$$set --retry timeout && \
	  $(PIGI) recheck --dataset data/$$set --model $(RECHECK_MODEL) --top 5 --workers 2 && \
	  $(PIGI) recheck --dataset data/$$set --model $(RECHECK2_MODEL) --top 10 --seed 5 --workers 2 && \
	  $(PIGI) recheck --dataset data/$$set --unspent --seed 6 --workers 2 || exit 1; \
	done

# The shipped checkpoint remade (docs/model.md, "Shipped checkpoint"): its command, on the
# datasets as they were when it was trained (SHIPPED_DATA: before the second recheck pass),
# into build/fridges.pt, its calibration fitted on them when training ends. About 23
# minutes here.
SHIPPED_DATA ?= f47e523
model: $(STAMP)
	for set in table-to-fridge fridge-to-fridge fridge-to-fridge-stapler; do \
	  mkdir -p build/shipped-data/$$set && \
	  git show $(SHIPPED_DATA):data/$$set/problems.jsonl.gz > build/shipped-data/$$set/problems.jsonl.gz || exit 1; \
	done
	$(PIGI) train --dataset build/shipped-data/table-to-fridge --dataset build/shipped-data/fridge-to-fridge \
	  --out build/fridges.pt --epochs 20 --batch-problems 4 --threads 2 --max-minutes 29 --max-len 56 \
	  --seed 0 --loss bce+listwise --door-poses --plan-values --context-once --plan-causal --step-loss 1 \
	  --select sampled_infeasible_before_mean --balance-datasets

# The evaluation of docs/results/ (issue 8; its four evaluate runs took 17 minutes on the
# 2-core machine that made the committed rows, the studies after them 40):
# baseline-paper (the paper's baseline), baseline (ours, with the opening check), PIGI and
# Oracle on 50 held-out problems per set (seeds 100000-100049, 120 s cap per problem and
# planner); the unseen-category set the same way (the model zero-shot: no stapler in its
# training); the same with other draws (refine seed 1, the Oracle on the first run's
# labels); then the ablations and leave-one-asset-out.
DATASETS := --dataset data/table-to-fridge --dataset data/fridge-to-fridge
# The model studies train every model as the shipped one (docs/model.md), on a shorter budget
# (the committed studies were made with this STUDY at 45287ee: README).
STUDY := --loss bce+listwise --select top1 --batch-problems 4 --door-poses --plan-values --context-once --plan-causal --step-loss 1 --max-len 56 --threads 2 --balance-datasets
results: $(STAMP)
	$(PIGI) evaluate --problem-set table-to-fridge --n 50 --model models/fridges.pt --workers 2 --out docs/results/table-to-fridge
	$(PIGI) evaluate --problem-set fridge-to-fridge --n 50 --model models/fridges.pt --workers 2 --out docs/results/fridge-to-fridge
	$(PIGI) evaluate --problem-set fridge-to-fridge-stapler --n 50 --model models/fridges.pt --workers 2 --out docs/results/fridge-to-fridge-stapler
	for set in table-to-fridge fridge-to-fridge fridge-to-fridge-stapler; do \
	  $(PIGI) evaluate --problem-set $$set --n 50 --planners baseline,pigi,oracle --refine-seed 1 \
	    --oracle-labels docs/results/$$set/oracle_labels.json --model models/fridges.pt --workers 2 \
	    --out docs/results/redrawn/$$set || exit 1; \
	done
	$(PIGI) evaluate-ablations $(DATASETS) $(STUDY) --out docs/results --epochs 6 --max-minutes 6
	$(PIGI) evaluate-generalisation $(DATASETS) $(STUDY) --out docs/results --epochs 4 --max-minutes 4

clean:
	rm -rf $(VENV) build .pytest_cache
