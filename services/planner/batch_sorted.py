"""The batch-sorted TAMP planner (Algorithm 1 of the paper).

A batch of k task plans from K*, scored together; plans scored below the threshold are
set aside, the rest refined in descending score (ties: shorter first); the first plan
that refines, and whose trajectory the validator accepts, is the solution. When the batch
is used up, the next comes from K*, in one search for all the rest (`batch_sizes`); when K*
has no more, the set-aside plans are refined too, at lower priority, so the planner stays
complete. From the authors' code: a first batch in which at most one plan passes the
threshold keeps every plan scored over `FALLBACK` (`batch_floor`).

Ours, beyond the paper (`demote`, on except for `baseline-paper`): a plan that would meet
a failure again (the same action from the same symbolic state, or with the doors and items
the failure blamed as they were) is set aside too (`failed_steps.py`), and refined after
the set-aside plans that meet none; so is a plan that pulls a door of a body no goal
involves (`_uninvolved_pulls`), refined after the set-aside plans that pull none. When
every plan has failed, each is tried again with fresh samples, the likeliest tries first
(`retries`): a plan scored sure is tried in every round before a doubted one is tried
again.

Ours, optional (`first_draws`): a plan's search runs in turns of that many candidate
draws (`refiner.Search`), so a plan not refined in its turn waits, its search stopped where
it stood, while other plans have theirs, and goes on later from there: no draw is made
twice. Most feasible plans refine within a third of the budget's draws, while an
infeasible plan that reaches sampling spends them all. With a scorer whose scores are odds,
a stopped search goes on as soon as its odds after the draws it made (`stopped_odds`) beat
the next plan's score; with another (the Baseline), once the plans scored higher have had
their turns, and then to its end. Where a search's draws failed by its first stop counts
for demotion as a failure does (a plan that would meet it waits), and a search still
stopped when the planner ends is recorded as `stopped`, with its draws and seconds.

Ours, on by default (`early_retries`): with a scorer whose scores are feasibility odds (PIGI,
the Oracle; not the Baseline, whose 1.0 says nothing), a plan that failed in sampling is
tried again with fresh draws before the set-aside plans whose scores its odds after the
failure (`retry_odds`) beat, instead of after every plan has had its first try. The plans
that passed the threshold keep their first pass as it is: retries among them went before
plans the model was as sure of and cost more than they saved (docs/model.md).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

from services.planner.failed_steps import FailedSteps
from services.planner.refinement.outcome import Refinement
from services.planner.refinement.refiner import Budget, Refiner, Search
from services.planner.remote_scorer import ScorerUnavailable
from services.planner.scoring import Preparation, Scorer
from services.planner.task_planning import plan_topk
from services.planner.validator import Violation, validate
from shared.domain.symbolic import ground, involved_bodies
from shared.schemas import ActionName, Problem, TaskPlan
from shared.schemas.outcome import AttemptPass, AttemptStatus, PlannerName
from shared.schemas.solution import PlanAttempt, Solution, Statistics

THRESHOLD = 0.5
# The authors' rule for a batch the model doubts (NOTES.md): when at most one of its plans
# passes the threshold, every plan of the batch scored over this floor is refined in turn.
FALLBACK = 1e-4
# A feasible plan's search that has not refined after some draws refines within the next
# FEASIBLE_HALF_DRAWS draws about half the time (`bench/draws_to_refine.py`: 30
# fridge-to-fridge training problems' solutions, 8 fresh seeds each, 45% not refined after
# 10 draws, 25% after 20, 15% after 30).
FEASIBLE_HALF_DRAWS = 10
# How often a feasible plan fails one refinement at the default budget: the solutions of 30
# training problems per Fridges set refined again in 85% and 84% of fresh tries
# (`bench/draws_to_refine.py`; 0.3 from the refiner before the first action drew until the
# budget is out; the 50 test problems per set, draw 0, were decided alike with either).
FEASIBLE_FAILS = 0.15
# The passes in which a plan has its first try (its search in turns, with `first_draws`).
FIRST_TRIES = frozenset({AttemptPass.FIRST, AttemptPass.SET_ASIDE})
# The failures fresh draws may undo (`early_retries`): a sampler ran out, or the budget did.
SAMPLED = frozenset({AttemptStatus.FAILURE, AttemptStatus.TIMEOUT})


@dataclass(frozen=True)
class PlannerConfig:
    k: int = 100
    budget: Budget = field(default_factory=Budget)
    threshold: float = THRESHOLD
    # A batch in which at most one plan passes `threshold` keeps its plans scored over this
    # floor (`batch_floor`); None: every batch keeps only the plans passing the threshold.
    fallback: float | None = FALLBACK
    max_batches: int = 3  # K* proposes at most k * max_batches plans
    max_seconds: float | None = None  # overall cap; None plans until the rounds run out
    rounds: int = 3  # tries of each plan, each with fresh samples (after the first: retries)
    seed: int = 0
    # The checks before sampling, and K* told which items no side grasp carries through a
    # front (off: the paper's baseline, which knows neither).
    precheck: bool = True
    demote: bool = True  # set aside plans that take a step that failed (off: the paper's)
    # A plan's search runs in turns of this many draws (None: at once); see the module doc.
    first_draws: int | None = None
    # Retry a plan that failed in sampling before the set-aside plans its odds beat (for a
    # scorer whose scores are odds; on by default); see the module doc.
    early_retries: bool = True

    @property
    def turn_draws(self) -> int | None:
        """The draws of a search's turn, when a turn ends before the budget's draws do."""
        if self.first_draws is None or self.first_draws >= self.budget.attempts:
            return None
        return self.first_draws

    @classmethod
    def from_options(
        cls,
        *,
        planner: PlannerName | str = PlannerName.BASELINE,
        k: int = 100,
        plan_seconds: float | None = None,
        plan_attempts: int | None = None,
        threshold: float = THRESHOLD,
        max_seconds: float | None = None,
        seed: int = 0,
        precheck: bool | None = None,
        demote: bool | None = None,
        first_draws: int | None = None,
        early_retries: bool = True,
    ) -> PlannerConfig:
        """The one place a config is built from user options (CLI, jobs, dataset
        generation, evaluation). Unset budgets take the refiner's defaults; an unset
        `precheck` or `demote` takes the planner's (off only for `baseline-paper`)."""
        default = Budget()
        budget = Budget(
            seconds=default.seconds if plan_seconds is None else plan_seconds,
            attempts=default.attempts if plan_attempts is None else plan_attempts,
        )
        return cls(
            k=k,
            budget=budget,
            threshold=threshold,
            max_seconds=max_seconds,
            seed=seed,
            precheck=PlannerName(planner).precheck if precheck is None else precheck,
            demote=PlannerName(planner).demotes if demote is None else demote,
            first_draws=first_draws,
            early_retries=early_retries,
        )


def batch_sizes(config: PlannerConfig) -> list[int]:
    """How many plans each K* search asks for: k, then all the rest at once. Each search
    starts afresh and costs more the more plans it finds, so the rest in one search costs
    less than in steps of k; and past its first batch, the batches of k ran on to the last
    (PIGI on both Fridges sets, 19 of 19 problems: once the first batch's plans fail, the
    next batch's longer ones score low too)."""
    return sorted({config.k, config.k * config.max_batches})


def batch_floor(scores: list[float], config: PlannerConfig, first: bool = True) -> float:
    """The score under which a plan of a batch is set aside: the threshold, or, when at
    most one plan of the first batch passes it, `config.fallback` (the authors' rule).
    `scores` are those of the plans the planner would refine (not the ones pulling a door
    no goal involves). A model that doubts every plan of the first batch still orders
    them: its best-scored plans below the threshold were the solution on most problems
    where PIGI asked K* for more, while the further search cost 0.4-1 s and its longer
    plans scored lower still (docs/model.md). A later batch keeps the threshold: the plans
    the first set aside, scored higher, go before its doubted ones. A batch of plans
    scored alike (the Baseline's, 1.0 each) or of known labels (the Oracle's, 0 or 1)
    keeps what it kept."""
    if not first or config.fallback is None or sum(s >= config.threshold for s in scores) > 1:
        return config.threshold
    return min(config.threshold, config.fallback)


def _ordered(plans: list[TaskPlan], scores: list[float]) -> list[tuple[float, TaskPlan]]:
    return sorted(zip(scores, plans, strict=True), key=lambda sp: (-sp[0], len(sp[1])))


def plan(
    problem: Problem,
    scorer: Scorer,
    config: PlannerConfig = PlannerConfig(),
    on_attempt: Callable[[PlanAttempt], None] | None = None,
    on_start: Callable[[int, float, TaskPlan], None] | None = None,
) -> Solution:
    """Plan until a task plan refines (or the plans or `max_seconds` run out).

    `on_start(i, score, plan)` and `on_attempt(record)` report progress as it happens.
    """
    start = time.perf_counter()
    stats = Statistics()
    seen: set[str] = set()
    deferred: list[tuple[float, TaskPlan]] = []
    failed = FailedSteps(ground(problem, grasp_fit=config.precheck))
    uninvolved = _uninvolved_pulls(problem) if config.demote else lambda task_plan: False
    early = config.early_retries and getattr(scorer, "probabilities", False)
    waiting: list[tuple[float, TaskPlan, int]] = []  # failed in sampling: (score, plan, round)
    retried: set[tuple[str, int]] = set()  # (skeleton, round) tried early
    with (
        Refiner(
            problem, budget=config.budget, seed=config.seed, precheck=config.precheck
        ) as refiner,
        Stopped(early) as stopped,
    ):
        turn = config.turn_draws

        def attempt(
            score: float,
            task_plan: TaskPlan | Search,
            seed: int | None = None,
            round_: int | None = 0,
            tried_in: AttemptPass = AttemptPass.FIRST,
        ) -> Solution | None:
            """Refine `task_plan` in the pass `tried_in`, with draws from `seed` (default
            the refiner's), or give a stopped search (`first_draws`) its next turn. A plan's
            first search stops after a turn's draws; a try of `round_` that fails in
            sampling waits for the next round's early retry (`early_retries`; None: it
            does not)."""
            if isinstance(task_plan, Search):
                search, task_plan, tried_in = task_plan, task_plan.plan, AttemptPass.SECOND_TRY
                draws = turn if early else None
            else:
                draws = turn if tried_in in FIRST_TRIES else None
                search = None if draws is None else refiner.search(task_plan, None, seed)
            if on_start:
                on_start(len(stats.attempts) + 1, score, task_plan)
            if search is None:
                result = refiner.refine(task_plan, None, seed)
                stats.refinement_seconds += result.seconds
            else:
                spent = search.seconds
                result = search.run(draws)
                stats.refinement_seconds += search.seconds - spent
                if result is None:  # not a failure yet, but where its draws failed is news
                    stopped.add(score, search)
                    if search.turns == 1:
                        report = search.report()
                        failed.record(
                            task_plan,
                            report.status,
                            report.failed_action,
                            report.colliding,
                            report.sampler,
                        )
                    return None
            record = result.attempt(score, tried_in)
            t = time.perf_counter()
            solution = validated(problem, scorer.name, result, record, stats)
            stats.validation_seconds += time.perf_counter() - t
            stats.attempts.append(record)
            if on_attempt:
                on_attempt(record)
            if solution is not None:
                stats.success = True
                return solution
            if search is None or search.turns == 1:  # else recorded at its first stop
                failed.record(
                    task_plan, record.status, record.failed_action, record.colliding, record.sampler
                )
            stats.infeasible_refined += 1
            stats.prechecked += record.status == AttemptStatus.PRECHECK
            retry = None if round_ is None else round_ + 1
            if early and record.status in SAMPLED and retry is not None and retry < config.rounds:
                waiting.append((score, task_plan, retry))
            return None

        def early_tries(above: float) -> Solution | None:
            """The plans that failed in sampling, each tried again (the next round's
            draws) while its odds after its failures (`retry_odds`) beat `above`, the next
            set-aside plan's score; the likeliest first."""
            while waiting and not out_of_time():
                i = max(range(len(waiting)), key=lambda j: retry_odds(waiting[j][0], waiting[j][2]))
                score, task_plan, round_ = waiting[i]
                if retry_odds(score, round_) <= above:
                    return None
                waiting.pop(i)
                retried.add((task_plan.skeleton, round_))
                solution = attempt(
                    score, task_plan, config.seed + round_, round_, AttemptPass.EARLY_RETRY
                )
                if solution is not None:
                    return solution
            return None

        def second_tries(above: float | None = None) -> Solution | None:
            """The stopped searches (`first_draws`) that go on before a plan scored
            `above` has its first try (all when None), each for its next turn, the likeliest
            first (`Stopped.next`)."""
            while not out_of_time():
                found = stopped.next(above)
                if found is None:
                    return None
                solution = attempt(*found)
                if solution is not None:
                    return solution
            return None

        def out_of_time() -> bool:
            return config.max_seconds is not None and (
                time.perf_counter() - start > config.max_seconds
            )

        # The scorer's per-problem work (PIGI: images, encoding) runs beside the first K*.
        preparation = Preparation(scorer, problem)
        for batch, size in enumerate(batch_sizes(config)):
            found = plan_topk(problem, k=size, grasp_fit=config.precheck)
            stats.task_planning_seconds += found.seconds
            fresh = [p for p in found.plans if p.skeleton not in seen]
            seen.update(p.skeleton for p in fresh)
            stats.candidates += [p.skeleton for p in fresh]
            stats.plans_considered = len(seen)
            if fresh:
                t = time.perf_counter()
                preparation.wait()  # what K* did not hide counts as scoring
                stats.scoring_preparation_seconds = preparation.seconds
                try:
                    scores = scorer.score(problem, fresh)
                except ScorerUnavailable:
                    # Planning goes on without the model: baseline order, and say so.
                    stats.scorer_unavailable = True
                    scores = [1.0] * len(fresh)
                stats.scoring_seconds += time.perf_counter() - t
                ordered = [(s, p, uninvolved(p)) for s, p in _ordered(fresh, scores)]
                kept = [s for s, _, idle in ordered if not idle]
                floor = batch_floor(kept, config, first=batch == 0)
                for score, task_plan, idle in ordered:
                    if score < floor or idle:
                        deferred.append((score, task_plan))
                        continue
                    solution = second_tries(above=score)  # better-scored plans first
                    if solution is not None:
                        return _finish(solution, stats, start, stopped)
                    if config.demote and failed.covers(task_plan):
                        stats.demoted += 1
                        deferred.append((score, task_plan))
                        continue
                    if out_of_time():
                        break
                    solution = attempt(score, task_plan)
                    if solution is not None:
                        return _finish(solution, stats, start, stopped)
            # Before K*'s next batch, whose plans go first only from the threshold up.
            solution = second_tries(above=config.threshold)
            if solution is not None:
                return _finish(solution, stats, start, stopped)
            if found.exhausted or out_of_time():
                break

        def later(sp: tuple[float, TaskPlan]) -> tuple:
            demoted = failed.failures(sp[1]) if config.demote else 0
            return (demoted, uninvolved(sp[1]), -sp[0], len(sp[1]))

        # Each set-aside plan's place is decided when its turn comes: a failure among them
        # demotes the plans that take the same step, as in the first pass, and a step that
        # failed more often goes later.
        while deferred and not out_of_time():
            score, task_plan = deferred.pop(
                min(range(len(deferred)), key=lambda i: later(deferred[i]))
            )
            solution = (
                second_tries(above=score)
                or early_tries(above=score)
                or attempt(score, task_plan, tried_in=AttemptPass.SET_ASIDE)
            )
            if solution is not None:
                return _finish(solution, stats, start, stopped)
        solution = second_tries()
        if solution is not None:
            return _finish(solution, stats, start, stopped)
        # Refinement samples: a plan that failed may refine with fresh samples. Each plan
        # is tried again with new seeds, one per round, the likeliest tries first.
        counts = failed.failures if config.demote else None
        for score, task_plan, round_ in retries(stats.attempts, config.rounds, counts):
            if out_of_time():
                break
            if (task_plan.skeleton, round_) in retried:
                continue
            solution = attempt(score, task_plan, config.seed + round_, None, AttemptPass.RETRY)
            if solution is not None:
                return _finish(solution, stats, start, stopped)
        stats.attempts += stopped.records()
    stats.total_seconds = time.perf_counter() - start
    return Solution(problem=problem, planner=scorer.name, statistics=stats)


def retry_odds(score: float, failed: int) -> float:
    """The odds that a plan is feasible after `failed` failed refinements, its score read as
    the odds before any: a feasible plan fails a refinement `FEASIBLE_FAILS` of the time,
    an infeasible one always. A score of 1 (the Baseline's, a label the Oracle knows) stays
    1; a score of 0 stays 0."""
    return _odds_after(score, FEASIBLE_FAILS**failed)


def _odds_after(score: float, unrefined: float) -> float:
    """The odds that a plan is feasible after evidence that a feasible plan shows with
    probability `unrefined` and an infeasible one always (no refinement yet), its score
    read as the odds before it; a score is clipped to [0, 1]."""
    p = min(max(score, 0.0), 1.0)
    kept = p * unrefined
    doubt = 1.0 - p
    return kept / (kept + doubt) if kept + doubt > 0 else 0.0


def retries(
    attempts: list[PlanAttempt], rounds: int, failures: Callable[[TaskPlan], int] | None = None
) -> list[tuple[float, TaskPlan, int]]:
    """The tries after the first pass, once every plan has failed: each plan tried once more
    in each round 1..rounds-1 (its draws from the round's seed), as (score, plan, round), the
    likeliest first (`retry_odds` after the tries before it), then the earlier round, then
    (with `failures`, demotion's count) the plan meeting fewer recorded failures, then the
    shorter. So a plan the scorer is sure of is tried in every round before a doubted one is
    tried again (the Baseline's plans, all scored alike, go round by round), and the first
    pass's order (its batches, what it set aside) counts no more. The plans a precheck
    refused go last: a precheck's draws (the placements it tries through an opening) are the
    round's, so one may pass them another time, but seldom."""
    plans: dict[str, tuple[float, TaskPlan]] = {}
    refused: set[str] = set()
    for a in attempts:
        plans.setdefault(a.plan, (a.score, TaskPlan.parse(a.plan)))
        if a.status == AttemptStatus.PRECHECK:
            refused.add(a.plan)
    met = {skeleton: failures(tp) if failures else 0 for skeleton, (_, tp) in plans.items()}

    def key(item: tuple[float, TaskPlan, int]) -> tuple:
        score, task_plan, round_ = item
        skeleton = task_plan.skeleton
        odds = retry_odds(score, round_)
        return (skeleton in refused, -odds, round_, met[skeleton], len(task_plan))

    tries = [(s, tp, r) for s, tp in plans.values() for r in range(1, rounds)]
    return sorted(tries, key=key)


def _uninvolved_pulls(problem: Problem) -> Callable[[TaskPlan], bool]:
    """Whether a plan pulls a door of a body that holds neither a goal region nor a goal
    item (`involved_bodies`: the other fridge of table-to-fridge). Opening a door wider
    clears no way into another body, so such a pull is at best idle and the plan is set
    aside as a plan scored under the threshold is, behind those that pull none."""
    involved = involved_bodies(problem)

    def uninvolved(task_plan: TaskPlan) -> bool:
        return any(
            a.name == ActionName.PULL and a.args[0].split("::")[0] not in involved
            for a in task_plan.actions
        )

    return uninvolved


def stopped_odds(score: float, draws: int) -> float:
    """The odds that a plan is feasible once its search has made `draws` draws without
    refining, its score read as the odds before any: a feasible plan's search goes
    `FEASIBLE_HALF_DRAWS` draws more without refining half the time."""
    return _odds_after(score, 0.5 ** (draws / FEASIBLE_HALF_DRAWS))


class Stopped:
    """The searches stopped after a turn (`first_draws`), each with its plan's score.
    With odds (`odds`), one goes on before a plan scored `above` while its `stopped_odds`
    beat that score, the likeliest first; without, while its own score does, in the
    order they stopped. Closed (`with`), it gives up the searches left."""

    def __init__(self, odds: bool) -> None:
        self.odds = odds
        self._searches: list[tuple[float, Search]] = []

    def add(self, score: float, search: Search) -> None:
        self._searches.append((score, search))

    def next(self, above: float | None = None) -> tuple[float, Search] | None:
        """The (score, search) to go on with before a plan scored `above` (None: any)."""
        if not self._searches:
            return None
        if self.odds:
            i = max(
                range(len(self._searches)),
                key=lambda j: stopped_odds(self._searches[j][0], self._searches[j][1].draws),
            )
            score, search = self._searches[i]
            ahead = stopped_odds(score, search.draws)
            if above is not None and ahead <= above:
                return None
            return self._searches.pop(i)
        for i, (score, _) in enumerate(self._searches):
            if above is None or score > above:
                return self._searches.pop(i)
        return None

    def __enter__(self) -> Stopped:
        return self

    def records(self) -> list[PlanAttempt]:
        """The searches still stopped, as attempts (`AttemptStatus.STOPPED`) with their
        draws and seconds so far, in the order they stopped."""
        return [
            search.report().attempt(
                score, AttemptPass.FIRST if search.turns == 1 else AttemptPass.SECOND_TRY
            )
            for score, search in self._searches
        ]

    def __exit__(self, *exc: object) -> None:
        for _, search in self._searches:
            search.close()
        self._searches.clear()


def validated(
    problem: Problem,
    planner: str,
    result: Refinement,
    record: PlanAttempt,
    stats: Statistics | None = None,
) -> Solution | None:
    """The solution a successful refinement gives, once the validator accepts it; None if
    the refinement failed. No solution leaves unvalidated: a refused one is marked in
    `record` as this plan's failure (status invalid, with the violation)."""
    if not result.success:
        return None
    solution = Solution(
        problem=problem,
        planner=planner,
        plan=result.plan,
        bindings=result.bindings,
        segments=result.segments,
        statistics=stats or Statistics(),
    )
    try:
        validate(solution)
    except Violation as violation:
        record.status, record.violation = AttemptStatus.INVALID, str(violation)
        return None
    return solution


def _finish(solution: Solution, stats: Statistics, start: float, stopped: Stopped) -> Solution:
    stats.attempts += stopped.records()
    stats.total_seconds = time.perf_counter() - start
    solution.statistics = stats
    return solution
