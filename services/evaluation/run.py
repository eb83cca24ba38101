"""Running the planners on held-out problems: one row per (problem, planner), resumable.

Problems come only from the reserved test seed range. By default four planners run: the
paper's baseline (`baseline-paper`: length order, no opening precheck), ours (`baseline`:
length order with the opening check), `pigi` and `oracle`. For each problem the planners run
back to back (interleaved per problem, so machine noise hits all alike), with the same
k and budgets. The Oracle refines only what a labelling run found feasible for that very
problem: the Baseline's run is that labelling run (it refines plans in length order
until one succeeds), and its labels are recorded in `oracle_labels.json`, so the Oracle
can be rerun on its own (`pigi plan --planner oracle --labels ...`). Given labels
(`oracle_labels`: another run's `oracle_labels.json`), the Oracle refines by those and no
Baseline runs for it: with another refinement seed (`planner.seed`), the Oracle then knows
which plans are feasible but not how this run's draws fall.

Rows are appended to `results.jsonl` as each problem finishes; a rerun skips finished
(problem, planner) pairs.
"""

from __future__ import annotations

import functools
import json
from collections.abc import Callable
from concurrent.futures import as_completed
from dataclasses import dataclass, field, replace
from multiprocessing import get_context
from pathlib import Path

from services.evaluation.draws import row_draws
from services.planner.batch_sorted import PlannerConfig
from services.planner.dataset.seeds import TEST_SEED_START
from services.planner.scoring import read_labels
from shared.schemas import Problem
from shared.schemas.outcome import PlannerName
from shared.schemas.solution import Solution
from shared.worker_pool import worker_pool

# the default set, in report order; any PlannerName may be asked for
PLANNERS = ("baseline-paper", "baseline", "pigi", "oracle")
MAX_SECONDS = 120.0  # per problem and planner, as the planning bench


@dataclass(frozen=True)
class EvaluateConfig:
    problem_set: str
    n: int
    out: Path
    planners: tuple[str, ...] = PLANNERS
    model: str | None = None  # pigi in-process: a checkpoint
    via: str = "process"  # or "http": through the planner API at planner_url
    planner_url: str | None = None
    workers: int = 1
    planner: PlannerConfig = field(
        default_factory=lambda: PlannerConfig.from_options(max_seconds=MAX_SECONDS)
    )
    # The Oracle's labels from another run (`read_labels`), keyed as `oracle_labels.json`;
    # None: this run's Baseline labels each problem.
    oracle_labels: dict[str, dict[str, float]] | None = None

    def planner_config(self, planner: str) -> PlannerConfig:
        """The shared k, budgets and cap, with this planner's own precheck and demotion
        defaults (off for baseline-paper): planners differ in what they are, never in
        their budgets."""
        name = PlannerName(planner)
        return replace(self.planner, precheck=name.precheck, demote=name.demotes)

    def seeds(self) -> list[int]:
        return [TEST_SEED_START + i for i in range(self.n)]

    def label_keys(self) -> list[str]:
        """The problems' keys in `oracle_labels.json`."""
        return [_key(self, seed) for seed in self.seeds()]

    def draws(self) -> dict:
        """What each row records of where its draws and the Oracle's labels came from, and
        how each plan spends its draws: a rerun into the same `out` must match it
        (`mismatch`)."""
        return {
            "refine_seed": self.planner.seed,
            "labels_given": self.oracle_labels is not None,
            "first_draws": self.planner.first_draws,
            "early_retries": self.planner.early_retries,
        }

    def model_digest(self) -> str | None:
        """What PIGI's rows record of the model that scored them: the checkpoint's sha256
        (its first 16 digits), in-process; None over HTTP, where the scorer's model is the
        service's."""
        if self.via == "http" or self.model is None or "pigi" not in self.planners:
            return None
        return _model_digest(self.model)

    def order(self) -> list[str]:
        """Baseline first when the Oracle runs on this run's labels: the Baseline's run
        labels the problem for it."""
        chosen = list(self.planners)
        if "oracle" in chosen and self.oracle_labels is None:
            chosen = ["baseline", *[p for p in chosen if p != "baseline"]]
        return chosen


def oracle_labels(solution: Solution) -> dict[str, float]:
    """What a Baseline run learnt of its problem: its solution feasible, the plans it refined
    and failed infeasible (within the budget)."""
    labels = {a.plan: 0.0 for a in solution.statistics.attempts if not a.success}
    if solution.plan is not None:
        labels[solution.plan.skeleton] = 1.0
    return labels


def row_of(problem: Problem, planner: str, solution: Solution, via: str) -> dict:
    from services.planner.validator import verdict

    s = solution.statistics
    valid = verdict(solution)
    return {
        "problem_set": problem.problem_set,
        "seed": problem.seed,
        "planner": planner,
        "via": via,
        "success": s.success,
        "valid": valid,
        "total_seconds": s.total_seconds,
        "task_planning_seconds": s.task_planning_seconds,
        "scoring_seconds": s.scoring_seconds,
        "refinement_seconds": s.refinement_seconds,
        "plans_refined": len(s.attempts),
        "infeasible_refined": s.infeasible_refined if s.success else None,
        # of those, the ones that reached sampling (the opening check refuses the rest in ms)
        "infeasible_sampled": s.infeasible_refined - s.prechecked if s.success else None,
        "scorer_unavailable": s.scorer_unavailable,
        "plan": solution.plan.skeleton if solution.plan is not None else None,
        # time spent refining plans that failed: what a better ordering would save
        "wasted_seconds": sum(a.seconds for a in s.attempts if not a.success),
        "candidates": len(s.candidates),
        "code": _code(),  # the version that planned this row (a resumed run may mix them)
        # the scorer's belief in the plan that refined, and the planner's pass that tried it
        # (`set aside`: after every plan over its batch's floor)
        "solution_score": next((a.score for a in s.attempts if a.success), None),
        "solution_tried_in": next((a.tried_in.value for a in s.attempts if a.success), None),
    }


@functools.cache
def _model_digest(path: str) -> str:
    """A checkpoint's digest, once per process (it does not change during a run)."""
    from services.scorer.checkpoint import checkpoint_sha256

    return checkpoint_sha256(path)[:16]


@functools.cache
def _code() -> str:
    """The code version, once per process (it does not change during a run)."""
    from services.planner.dataset.generate import code_version

    return code_version()


_SCORERS: dict[str, object] = {}  # per worker process: the pigi model loads once


def scorer_for(
    planner: str, problem: Problem, model: str | None, labels: dict[str, float] | None = None
):
    """The scorer `planner` plans `problem` with in this process: length order for the
    Baselines, `labels` for the Oracle, the checkpoint at `model` for PIGI (loaded once per
    process)."""
    from services.planner.scoring import BaselineScorer, OracleScorer, problem_key

    if planner in (PlannerName.BASELINE, PlannerName.BASELINE_PAPER):
        return BaselineScorer(name=planner)
    if planner == PlannerName.ORACLE:
        return OracleScorer({problem_key(problem): labels or {}})
    if "pigi" not in _SCORERS:
        from services.scorer.cli import load_scorer

        _SCORERS["pigi"] = load_scorer(model)
    return _SCORERS["pigi"]


def _in_process(config: EvaluateConfig) -> Callable:
    from services.planner.batch_sorted import plan

    def run(problem: Problem, planner: str, labels: dict[str, float] | None) -> Solution:
        scorer = scorer_for(planner, problem, config.model, labels)
        return plan(problem, scorer, config.planner_config(planner))

    return run


def _over_http(config: EvaluateConfig) -> Callable:
    from services.client import PlannerClient
    from shared.schemas.jobs import JobRequest, PlanOptions

    p = config.planner

    def run(problem: Problem, planner: str, labels: dict[str, float] | None) -> Solution:
        own = config.planner_config(planner)
        options = PlanOptions(
            k=p.k,
            plan_seconds=p.budget.seconds,
            plan_attempts=p.budget.attempts,
            max_seconds=p.max_seconds,
            threshold=p.threshold,
            refine_seed=p.seed,
            precheck=own.precheck,
            demote=own.demote,
            first_draws=own.first_draws,
            early_retries=own.early_retries,
        )
        request = JobRequest(
            problem=problem,
            planner=planner,
            labels=labels if planner == PlannerName.ORACLE else None,
            options=options,
        )
        with PlannerClient(config.planner_url, timeout=60.0) as client:
            job = client.submit(request)
            status = client.wait(job.id, timeout=(p.max_seconds or 600) * 3 + 120)
        if status.result is None:
            raise RuntimeError(f"job {job.id} ended {status.state}: {status.error}")
        return status.result.solution

    return run


def evaluate_problem(
    config: EvaluateConfig, seed: int, done: set[str], labels: dict[str, float] | None
) -> tuple[list[dict], dict[str, float] | None]:
    """Rows for the planners not yet done on this problem, and its oracle labels (from this
    run's Baseline, else the recorded ones)."""
    from services.planner.problems import generate_problem

    problem = generate_problem(config.problem_set, seed)
    run = _over_http(config) if config.via == "http" else _in_process(config)
    rows = []
    for planner in config.order():
        if planner in done:
            continue
        if planner == "oracle" and labels is None:
            raise RuntimeError(f"seed {seed}: no oracle labels recorded and no baseline run")
        solution = run(problem, planner, labels)
        if planner == "baseline" and config.oracle_labels is None:
            labels = oracle_labels(solution)
        row = {**row_of(problem, planner, solution, config.via), **config.draws()}
        if planner == "pigi":
            row["model"] = config.model_digest()
        rows.append(row)
    return rows, labels


def _key(config: EvaluateConfig, seed: int) -> str:
    return f"{config.problem_set}:{seed}"  # services.planner.scoring.problem_key


def mismatch(config: EvaluateConfig) -> str | None:
    """Why the rows already in `config.out` are not this run's to resume (other draws, the
    Oracle's labels from elsewhere, another way of spending draws, PIGI rows another model
    scored), or None."""
    want = config.draws()
    model = config.model_digest()
    for row in read_rows(config.out / "results.jsonl"):
        if row["problem_set"] != config.problem_set:
            continue
        have = row_draws(row)
        if have != want:
            return f"{config.out} holds rows made with {_described(have)}; use another --out"
        if model is not None and row["planner"] == "pigi" and row.get("model") != model:
            made = row.get("model") or "a model it did not record"
            return (
                f"{config.out} holds PIGI rows scored by {made}, not {config.model} "
                f"({model}); use another --out"
            )
    return None


def _described(draws: dict) -> str:
    source = "given labels" if draws["labels_given"] else "its own run's labels"
    words = [f"refine seed {draws['refine_seed']}", f"the Oracle on {source}"]
    if draws["first_draws"] is not None:
        words.append(f"--first-draws {draws['first_draws']}")
    words.append("--early-retries" if draws["early_retries"] else "--no-early-retries")
    return ", ".join(words)


def read_rows(path: Path) -> list[dict]:
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def evaluate(config: EvaluateConfig, progress: bool = True) -> list[dict]:
    """Run what is missing, appending to results.jsonl; returns all rows of this set."""
    from tqdm import tqdm

    config.out.mkdir(parents=True, exist_ok=True)
    rows_path = config.out / "results.jsonl"
    labels_path = config.out / "oracle_labels.json"
    rows = [r for r in read_rows(rows_path) if r["problem_set"] == config.problem_set]
    done: dict[int, set[str]] = {}
    for r in rows:
        done.setdefault(r["seed"], set()).add(r["planner"])
    if config.oracle_labels is not None:  # given: recorded beside the rows they made
        labels = {
            k: config.oracle_labels[k] for k in config.label_keys() if k in config.oracle_labels
        }
        labels_path.write_text(json.dumps({"labels": labels}, indent=1) + "\n")
    else:
        labels = read_labels(labels_path) if labels_path.exists() else {}
    todo = [s for s in config.seeds() if not set(config.order()) <= done.get(s, set())]
    bar = tqdm(total=len(todo), desc=f"evaluate {config.problem_set}", disable=not progress)
    context = get_context("spawn")
    with (
        rows_path.open("a") as sink,
        worker_pool(config.workers, mp_context=context) as pool,
    ):
        futures = {
            pool.submit(
                evaluate_problem,
                config,
                seed,
                done.get(seed, set()),
                labels.get(_key(config, seed)),
            ): seed
            for seed in todo
        }
        for future in as_completed(futures):
            new_rows, labelled = future.result()
            if labelled is not None and config.oracle_labels is None:
                # labels first: a row never lacks its oracle's labels
                labels[_key(config, futures[future])] = labelled
                labels_path.write_text(json.dumps({"labels": labels}, indent=1) + "\n")
            for row in new_rows:
                sink.write(json.dumps(row) + "\n")
            sink.flush()
            rows += new_rows
            bar.update()
    bar.close()
    return rows
