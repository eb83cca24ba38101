"""Training losses: BCE per plan, and ranking losses over each problem's plans.

The planner only uses a score to order one problem's plans, so a loss can ask for that
directly: `pairwise` is the logistic loss of every (feasible, infeasible) pair of a
problem scored the wrong way round; `listwise` is the negative log of the probability,
under a softmax over the problem's plans, that the first plan drawn is feasible. Problems
with no feasible or no infeasible plan add nothing to a ranking loss.

A ranking loss can leave out plans the planner pays nothing for (`exclude`: the opening
check refuses them in milliseconds, before any sampling), so it ranks the feasible plans
above the infeasible ones that cost sampling time, the planner's real objective.

It can also prefer the feasible plans that refine fastest (`gain`, from `cost_gains`): a
plan that opens one more door is often feasible at a fraction of the shortest's time, and
the planner's time is what a score is for. `listwise` then maximises the gain-weighted
probability of drawing a feasible plan first; `pairwise` weights each feasible plan's pairs.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from services.scorer.loss_names import ranking_of


def cost_gains(
    seconds: list[float | None], labels: list[int], sizes: list[int], power: float
) -> list[float]:
    """Per plan, how much a ranking loss wants it first among its problem's (consecutive
    runs of `sizes`) feasible plans: (the fastest feasible plan's seconds / its own) **
    `power`; 1 for infeasible plans and where seconds are unknown."""
    gains = [1.0] * len(labels)
    start = 0
    for size in sizes:
        idx = range(start, start + size)
        known = [i for i in idx if labels[i] == 1 and seconds[i] is not None and seconds[i] > 0]
        if known:
            fastest = min(seconds[i] for i in known)
            for i in known:
                gains[i] = (fastest / seconds[i]) ** power
        start += size
    return gains


def ranking_loss(
    kind: str,
    logits: torch.Tensor,
    labels: torch.Tensor,
    sizes: list[int],
    exclude: torch.Tensor | None = None,
    gain: torch.Tensor | None = None,
) -> torch.Tensor:
    """The mean over problems (consecutive runs of `sizes` plans) of the `kind` loss, over
    the plans `exclude` (a bool per plan) does not leave out, feasible plans weighted by
    `gain` (in (0, 1] per plan; None: all 1)."""
    keep = torch.ones_like(labels, dtype=torch.bool) if exclude is None else ~exclude.bool()
    gain = torch.ones_like(logits) if gain is None else gain.to(logits.dtype)
    terms = []
    groups = zip(
        torch.split(logits, sizes),
        torch.split(labels, sizes),
        torch.split(keep, sizes),
        torch.split(gain, sizes),
        strict=True,
    )
    for s, y, k, g in groups:
        s, y, g = s[k], y[k], g[k]
        pos, neg, w = s[y > 0.5], s[y < 0.5], g[y > 0.5]
        if len(pos) == 0 or len(neg) == 0:
            continue
        if kind == "pairwise":
            pairs = F.softplus(neg[None, :] - pos[:, None]).mean(1)
            terms.append((w * pairs).sum() / w.sum())
        elif kind == "listwise":
            terms.append(torch.logsumexp(s, 0) - torch.logsumexp(pos + torch.log(w), 0))
        else:
            raise ValueError(f"loss: unknown ranking loss {kind!r}")
    if not terms:
        return logits.sum() * 0.0  # keeps the graph; nothing to rank in this batch
    return torch.stack(terms).mean()


def total_loss(
    loss: str,
    logits: torch.Tensor,
    labels: torch.Tensor,
    sizes: list[int],
    bce: torch.Tensor,
    rank_weight: float = 1.0,
    exclude: torch.Tensor | None = None,
    gain: torch.Tensor | None = None,
) -> torch.Tensor:
    """`loss` as named in `loss_names.LOSSES`, given the model's (positive-weighted) BCE; `exclude`
    and `gain` shape the ranking term only (BCE still sees every plan alike)."""
    rank = ranking_of(loss)
    if rank is None:
        return bce
    term = ranking_loss(rank, logits, labels, sizes, exclude, gain)
    return term if loss == rank else bce + rank_weight * term
