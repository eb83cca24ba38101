"""Training losses: BCE per plan, and ranking losses over each problem's plans.

The planner only uses a score to order one problem's plans, so a loss can ask for that
directly: `pairwise` is the logistic loss of every (feasible, infeasible) pair of a
problem scored the wrong way round; `listwise` is the negative log of the probability,
under a softmax over the problem's plans, that the first plan drawn is feasible. Problems
with no feasible or no infeasible plan add nothing to a ranking loss.

A ranking loss can leave out plans the planner pays nothing for (`exclude`: the opening
check refuses them in milliseconds, before any sampling), so it ranks the feasible plans
above the infeasible ones that cost sampling time, the planner's real objective.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

RANKING = ("pairwise", "listwise")
LOSSES = ("bce", *RANKING, *(f"bce+{r}" for r in RANKING))


def check(loss: str) -> None:
    if loss not in LOSSES:
        raise ValueError(f"loss: unknown loss {loss!r}; choose one of {', '.join(LOSSES)}")


def ranking_loss(
    kind: str,
    logits: torch.Tensor,
    labels: torch.Tensor,
    sizes: list[int],
    exclude: torch.Tensor | None = None,
) -> torch.Tensor:
    """The mean over problems (consecutive runs of `sizes` plans) of the `kind` loss, over
    the plans `exclude` (a bool per plan) does not leave out."""
    keep = torch.ones_like(labels, dtype=torch.bool) if exclude is None else ~exclude.bool()
    terms = []
    groups = zip(
        torch.split(logits, sizes),
        torch.split(labels, sizes),
        torch.split(keep, sizes),
        strict=True,
    )
    for s, y, k in groups:
        s, y = s[k], y[k]
        pos, neg = s[y > 0.5], s[y < 0.5]
        if len(pos) == 0 or len(neg) == 0:
            continue
        if kind == "pairwise":
            terms.append(F.softplus(neg[None, :] - pos[:, None]).mean())
        elif kind == "listwise":
            terms.append(torch.logsumexp(s, 0) - torch.logsumexp(pos, 0))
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
) -> torch.Tensor:
    """`loss` as named in LOSSES, given the model's (positive-weighted) BCE; `exclude`
    leaves plans out of the ranking term only (BCE still sees every plan)."""
    head, _, rank = loss.partition("+")
    if head in RANKING:
        return ranking_loss(head, logits, labels, sizes, exclude)
    if not rank:
        return bce
    return bce + rank_weight * ranking_loss(rank, logits, labels, sizes, exclude)
