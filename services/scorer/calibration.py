"""A model's scores made feasibility odds: one scale and one bias on its logits (Platt).

Trained with BCE weighted towards the few positives and a listwise term over each
problem's plans, the network orders plans well but its sigmoid is no probability: on the
Fridges validation problems, plans it scores 0.7-0.9 refine about a third of the time
(docs/model.md, thirtieth look). The planner reads scores as odds: its threshold sets aside
the plans more likely infeasible than not, and its early retries weigh a failed plan's odds
after the failure against the next plan's score. `fit` finds the scale and bias that make
the scores odds on labelled plans (the training problems': the validation problems stay
unseen), by Newton's method on the log-loss (each step halved until the loss falls), so a
fit depends on its plans alone. Both are
monotone, so a plan's rank among a problem's plans, and every ranking measure, stay as
they were.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # torch is not imported for what reads metrics alone
    import torch

NEWTON_STEPS = 50
TOLERANCE = 1e-10  # the step's size at which the fit stops
RIDGE = 1e-6  # keeps the Newton system solvable on nearly separable plans


@dataclass(frozen=True)
class Calibration:
    """`scale * logit + bias`, fitted on `plans` labelled plans of `problems` problems
    (both 0 for the identity a model has until it is fitted)."""

    scale: float = 1.0
    bias: float = 0.0
    problems: int = 0
    plans: int = 0

    @property
    def fitted(self) -> bool:
        return self.plans > 0

    def logits(self, logits: torch.Tensor) -> torch.Tensor:
        return logits * self.scale + self.bias

    def probabilities(self, logits: torch.Tensor) -> torch.Tensor:
        """The odds a plan refines, from the network's logits."""
        return self.logits(logits).sigmoid()

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict | None) -> Calibration:
        return cls() if d is None else cls(**d)


IDENTITY = Calibration()


def fit(logits: np.ndarray, labels: np.ndarray, problems: int) -> Calibration:
    """The scale and bias of least log-loss for `labels` (0 or 1) given the network's
    `logits`, over plans of `problems` problems."""
    z = np.asarray(logits, dtype=np.float64)
    y = np.asarray(labels, dtype=np.float64)
    if z.shape != y.shape or z.ndim != 1:
        raise ValueError(f"logits and labels: one value per plan, got {z.shape} and {y.shape}")
    if not 0 < y.sum() < len(y):
        raise ValueError("labels: a calibration needs feasible and infeasible plans both")
    x = np.stack([z, np.ones_like(z)], axis=1)

    def loss(w: np.ndarray) -> float:
        t = x @ w
        return float(np.mean(np.logaddexp(0.0, t) - y * t))

    w = np.array([1.0, 0.0])  # the identity
    current = loss(w)
    for _ in range(NEWTON_STEPS):
        p = 0.5 * (1.0 + np.tanh(0.5 * (x @ w)))  # the sigmoid, without overflow
        gradient = x.T @ (p - y) / len(z)
        hessian = (x * (p * (1 - p))[:, None]).T @ x / len(z) + RIDGE * np.eye(2)
        step = np.linalg.solve(hessian, gradient)
        while loss(w - step) > current and float(np.abs(step).max()) >= TOLERANCE:
            step = step / 2  # a Newton step can overshoot far from the least
        w = w - step
        current = loss(w)
        if float(np.abs(step).max()) < TOLERANCE:
            break
    return Calibration(scale=float(w[0]), bias=float(w[1]), problems=problems, plans=len(z))


def log_loss(probabilities: np.ndarray, labels: np.ndarray) -> float:
    """The mean negative log-likelihood of `labels` under `probabilities`."""
    p = np.clip(np.asarray(probabilities, dtype=np.float64), 1e-12, 1 - 1e-12)
    y = np.asarray(labels, dtype=np.float64)
    return float(-np.mean(y * np.log(p) + (1 - y) * np.log(1 - p)))
