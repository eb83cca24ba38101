# Every target creates the virtual environment and installs the project on first use.
VENV ?= .venv
PY := $(VENV)/bin/python
PIGI := $(VENV)/bin/pigi
STAMP := $(VENV)/.installed-stamp

.PHONY: demo test test-slow lint format bench clean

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

test: $(STAMP)
	$(PY) -m pytest -q -m "not slow"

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
	$(PY) bench/render.py

clean:
	rm -rf $(VENV) build .pytest_cache
