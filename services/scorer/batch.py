"""Collate (problem features, plan tokens) into padded tensors for the model.

Sequence = plan tokens, goal tokens, init tokens. When it is longer than `max_len`, init
literals are dropped uniformly at random (with the given torch.Generator) and the kept
ones stay in their original order. Objects and values of the problems in a batch are
stacked once per distinct problem, so each object image is encoded once per batch.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from services.scorer.features import GOAL, INIT, OBJECT, PLAN, VALUE, Element, ProblemFeatures


@dataclass
class Item:
    feats: ProblemFeatures
    plan: list[list[Element]]
    label: float | None = None
    prechecked: bool = False  # the opening check refused it (costs the planner nothing)
    seconds: float | None = None  # what its refinement took, where it was refined
    failed_at: int | None = None  # the action an infeasible plan's refinement failed at


NO_STEP_TARGET = -1.0  # a step whose feasibility the labels do not say


def step_targets(items: list[Item]) -> torch.Tensor:
    """(B, longest plan) per action: 1 where the plan up to and including it refined, 0
    where it did not (the failed action and every one after it), `NO_STEP_TARGET` past a
    plan's end and for an infeasible plan whose failing action is unknown (never refined)."""
    out = torch.full((len(items), max(len(it.plan) for it in items)), NO_STEP_TARGET)
    for i, item in enumerate(items):
        n = len(item.plan)
        if item.label == 1:
            out[i, :n] = 1.0
        elif item.label == 0 and item.failed_at is not None:
            k = min(item.failed_at, n - 1)
            out[i, :k] = 1.0
            out[i, k:n] = 0.0
    return out


def _keep_init(n_init: int, budget: int, generator: torch.Generator | None) -> list[int]:
    if n_init <= budget:
        return list(range(n_init))
    if budget <= 0:
        return []
    chosen = torch.randperm(n_init, generator=generator)[:budget]
    return sorted(chosen.tolist())


def _distinct_problems(
    items: list[Item],
) -> tuple[dict[int, int], list[ProblemFeatures], list[tuple[int, int]]]:
    """The batch's problems, each once in order of first use: id(feats) -> problem number,
    their features, and where each problem's objects and values start in the batch."""
    problems: dict[int, int] = {}
    feats_list: list[ProblemFeatures] = []
    offsets: list[tuple[int, int]] = []
    n_obj = n_val = 0
    for item in items:
        if id(item.feats) not in problems:
            problems[id(item.feats)] = len(feats_list)
            feats_list.append(item.feats)
            offsets.append((n_obj, n_val))
            n_obj += len(item.feats.objects)
            n_val += len(item.feats.values)
    return problems, feats_list, offsets


def _problem_tensors(
    feats_list: list[ProblemFeatures], items: list[Item], with_images: bool
) -> dict[str, torch.Tensor]:
    """What every layout shares: the problems' objects and values stacked once each, and
    the items' labels when all have one."""
    out = {
        "slots": torch.from_numpy(
            np.concatenate([np.arange(len(f.objects)) for f in feats_list])
        ).long(),
        "has_image": torch.from_numpy(np.concatenate([f.has_image for f in feats_list])),
        "values": torch.from_numpy(np.concatenate([f.values for f in feats_list])),
    }
    if with_images:
        out["crops"] = torch.from_numpy(np.concatenate([f.crops for f in feats_list]))
    if all(item.label is not None for item in items):
        out["labels"] = torch.tensor([float(item.label) for item in items])
    return out


def collate(
    items: list[Item],
    max_len: int = 32,
    use_init: bool = True,
    use_values: bool = True,
    generator: torch.Generator | None = None,
    with_images: bool = True,
    seed: int | None = None,
) -> dict[str, torch.Tensor]:
    """Batch items into padded tensors. Init literals over the length are dropped with
    `generator` (training: a fresh draw each batch), or, given `seed`, with a generator
    seeded anew for each item, so a plan's tokens do not depend on the rest of the batch
    (scoring: batched and one-at-a-time scores agree)."""
    problems, feats_list, offsets = _distinct_problems(items)
    sequences = []
    for item in items:
        p = problems[id(item.feats)]
        f = item.feats
        init = f.init if use_init else []
        budget = max_len - len(item.plan) - len(f.goal)
        draw = torch.Generator().manual_seed(seed) if seed is not None else generator
        init = [init[i] for i in _keep_init(len(init), budget, draw)]
        seq = []
        for step, tok in enumerate(item.plan):
            seq.append((PLAN, step, tok))
        seq += [(GOAL, 0, tok) for tok in f.goal] + [(INIT, 0, tok) for tok in init]
        shifted = []
        for ttype, step, tok in seq:
            els = []
            for kind, idx in tok:
                if kind == VALUE and not use_values:
                    continue
                obj, val = offsets[p]
                offset = obj if kind == OBJECT else val if kind == VALUE else 0
                els.append((kind, idx + offset))
            shifted.append((ttype, step, els))
        sequences.append(shifted)
    b = len(items)
    t = max(len(s) for s in sequences)
    m = max(len(els) for s in sequences for _, _, els in s)
    kinds = np.zeros((b, t, m), dtype=np.int64)
    index = np.zeros((b, t, m), dtype=np.int64)
    ttype = np.zeros((b, t), dtype=np.int64)
    steps = np.zeros((b, t), dtype=np.int64)
    for i, seq in enumerate(sequences):
        for j, (tt, step, els) in enumerate(seq):
            ttype[i, j], steps[i, j] = tt, step
            if els:
                kinds[i, j, : len(els)], index[i, j, : len(els)] = zip(*els, strict=True)
    kinds, index = torch.from_numpy(kinds), torch.from_numpy(index)
    ttype, steps = torch.from_numpy(ttype), torch.from_numpy(steps)
    out = {"kinds": kinds, "index": index, "ttype": ttype, "steps": steps}
    return out | _problem_tensors(feats_list, items, with_images)


def _rows(tokens: list[list[Element]], use_values: bool) -> tuple[np.ndarray, np.ndarray]:
    """(N, M) kinds and indices of tokens, elements packed left as `collate` packs them."""
    kept = [[(k, i) for k, i in tok if use_values or k != VALUE] for tok in tokens]
    width = max((len(els) for els in kept), default=0)
    kinds = np.zeros((len(kept), width), dtype=np.int64)
    index = np.zeros((len(kept), width), dtype=np.int64)
    for j, els in enumerate(kept):
        if els:
            kinds[j, : len(els)], index[j, : len(els)] = zip(*els, strict=True)
    return kinds, index


def collate_plans(
    feats: ProblemFeatures,
    plans: list[list[list[Element]]],
    max_len: int = 32,
    use_init: bool = True,
    use_values: bool = True,
    seed: int = 0,
) -> dict[str, torch.Tensor]:
    """The tensors `collate` gives for one problem's plans (with `seed`, without images),
    built with the problem's goal and init rows laid out once rather than per plan: scoring
    a hundred plans of a problem spends its time on the model, not on Python loops. Every
    plan of one length keeps the same init literals (each plan's draw is seeded anew)."""
    goal_k, goal_i = _rows(feats.goal, use_values)
    init = feats.init if use_init else []
    init_k, init_i = _rows(init, use_values)
    init_width = (init_k > 0).sum(1) if len(init) else np.zeros(0, dtype=np.int64)
    plan_rows = [_rows(plan, use_values) for plan in plans]
    kept: dict[int, list[int]] = {}
    for plan in plans:
        budget = max_len - len(plan) - len(feats.goal)
        if budget not in kept:
            draw = torch.Generator().manual_seed(seed)
            kept[budget] = _keep_init(len(init), budget, draw)
    chosen = [kept[max_len - len(plan) - len(feats.goal)] for plan in plans]
    t = max(
        len(plan) + len(feats.goal) + len(keep) for plan, keep in zip(plans, chosen, strict=True)
    )
    m = max(
        [k.shape[1] for k, _ in plan_rows if len(k)]
        + ([goal_k.shape[1]] if len(feats.goal) else [])
        + [int(init_width[keep].max()) for keep in chosen if keep]
    )
    b, n_goal = len(plans), len(feats.goal)
    kinds = np.zeros((b, t, m), dtype=np.int64)
    index = np.zeros((b, t, m), dtype=np.int64)
    ttype = np.zeros((b, t), dtype=np.int64)
    steps = np.zeros((b, t), dtype=np.int64)
    for i, ((pk, pi), keep) in enumerate(zip(plan_rows, chosen, strict=True)):
        n = len(pk)
        kinds[i, :n, : pk.shape[1]], index[i, :n, : pk.shape[1]] = pk, pi
        ttype[i, :n], steps[i, :n] = PLAN, np.arange(n)
        g = slice(n, n + n_goal)
        kinds[i, g, : goal_k.shape[1]], index[i, g, : goal_k.shape[1]] = goal_k, goal_i
        ttype[i, g] = GOAL
        if keep:
            j = slice(n + n_goal, n + n_goal + len(keep))
            w = min(init_k.shape[1], m)
            kinds[i, j, :w], index[i, j, :w] = init_k[keep, :w], init_i[keep, :w]
            ttype[i, j] = INIT
    return {
        "kinds": torch.from_numpy(kinds),
        "index": torch.from_numpy(index),
        "ttype": torch.from_numpy(ttype),
        "steps": torch.from_numpy(steps),
        "slots": torch.arange(len(feats.objects)),
        "has_image": torch.from_numpy(feats.has_image),
        "values": torch.from_numpy(feats.values),
    }


def _context_rows(
    feats: ProblemFeatures,
    max_len: int,
    use_init: bool,
    use_values: bool,
    draw: torch.Generator | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A problem's context (goal tokens, then its init tokens, `max_len` at most in all):
    kinds, indices (T, M) and token types (T,)."""
    init = feats.init if use_init else []
    init = [init[i] for i in _keep_init(len(init), max_len - len(feats.goal), draw)]
    kinds, index = _rows(feats.goal + init, use_values)
    ttype = np.array([GOAL] * len(feats.goal) + [INIT] * len(init), dtype=np.int64)
    return kinds, index, ttype


def _stack(rows: list[tuple[np.ndarray, np.ndarray]], offsets: list[tuple[int, int]]):
    """Pad (T, M) kinds/index row blocks into (N, T, M) tensors, each block's object and
    value indices shifted by its problem's offsets."""
    t = max([1, *(len(k) for k, _ in rows)])
    m = max([1, *(k.shape[1] for k, _ in rows if k.size)])
    kinds = np.zeros((len(rows), t, m), dtype=np.int64)
    index = np.zeros((len(rows), t, m), dtype=np.int64)
    for i, ((k, ix), (obj, val)) in enumerate(zip(rows, offsets, strict=True)):
        if not k.size:
            continue
        shift = np.where(k == OBJECT, obj, 0) + np.where(k == VALUE, val, 0)
        kinds[i, : len(k), : k.shape[1]] = k
        index[i, : len(k), : k.shape[1]] = ix + shift
    return torch.from_numpy(kinds), torch.from_numpy(index)


def collate_split(
    items: list[Item],
    max_len: int = 32,
    use_init: bool = True,
    use_values: bool = True,
    generator: torch.Generator | None = None,
    with_images: bool = True,
    seed: int | None = None,
) -> dict[str, torch.Tensor]:
    """Batch items for a model that reads each problem's context once (`context_once`).

    The context of a problem (its goal and init tokens) does not depend on the plan, so it
    is laid out once per distinct problem (`ctx_kinds`, `ctx_index`, `ctx_ttype`: (P, Tc,
    M)), and each plan holds its own tokens alone (`kinds`, `index`, `ttype`, `steps`:
    (B, Tp, M)) with `problem` (B,) naming its context. `max_len` bounds a context; init
    literals over it are dropped once per problem, with `generator` (training) or a
    generator seeded with `seed` (scoring: a plan's tokens never depend on its batch)."""
    problems, feats_list, offsets = _distinct_problems(items)
    contexts = []
    for f in feats_list:
        draw = torch.Generator().manual_seed(seed) if seed is not None else generator
        contexts.append(_context_rows(f, max_len, use_init, use_values, draw))
    ctx_kinds, ctx_index = _stack([(k, i) for k, i, _ in contexts], offsets)
    ctx_ttype = torch.zeros(ctx_kinds.shape[:2], dtype=torch.int64)
    for p, (_, _, tt) in enumerate(contexts):
        ctx_ttype[p, : len(tt)] = torch.from_numpy(tt)
    owner = [problems[id(item.feats)] for item in items]
    plan_rows = [_rows(item.plan, use_values) for item in items]
    kinds, index = _stack(plan_rows, [offsets[p] for p in owner])
    ttype = torch.zeros(kinds.shape[:2], dtype=torch.int64)
    steps = torch.zeros(kinds.shape[:2], dtype=torch.int64)
    for i, item in enumerate(items):
        ttype[i, : len(item.plan)] = PLAN
        steps[i, : len(item.plan)] = torch.arange(len(item.plan))
    out = {
        "kinds": kinds,
        "index": index,
        "ttype": ttype,
        "steps": steps,
        "ctx_kinds": ctx_kinds,
        "ctx_index": ctx_index,
        "ctx_ttype": ctx_ttype,
        "problem": torch.tensor(owner, dtype=torch.int64),
    }
    return out | _problem_tensors(feats_list, items, with_images)


def collate_for(
    config,
    items: list[Item],
    generator: torch.Generator | None = None,
    with_images: bool = True,
    seed: int | None = None,
) -> dict[str, torch.Tensor]:
    """The batch layout a model with `config` (a `PigiConfig`) reads."""
    make = collate_split if config.context_once else collate
    return make(
        items, config.max_len, config.use_init, config.use_values, generator, with_images, seed
    )
