"""An ensemble of PIGINet models that share one config: a plan's logit is the mean of the
members' logits.

Members differ in their initialisation and training draws only (`pigi train --seed N
--split-seed 0`), so they share their vocabulary, features and validation problems; the
scorer featurises a problem once and each member encodes its objects and scores its
plans. It stands wherever a `PigiNet` does at inference (`Scorer`, `evaluate_checkpoint`).
"""

from __future__ import annotations

import torch
from torch import nn

from services.scorer.calibration import IDENTITY
from services.scorer.model import PigiNet, bce_loss


class PigiEnsemble(nn.Module):
    def __init__(self, members: list[PigiNet]) -> None:
        super().__init__()
        if not members:
            raise ValueError("an ensemble needs at least one member")
        first = members[0].config.to_dict()
        for i, m in enumerate(members[1:], start=1):
            if m.config.to_dict() != first:
                raise ValueError(f"member {i}: its config differs from member 0's")
        self.members = nn.ModuleList(members)
        self.config = members[0].config
        self.calibration = IDENTITY  # of the members' mean logit (`load_model`)

    def encode_objects(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """(M, O, d_model): each member's object embeddings."""
        return torch.stack([m.encode_objects(batch) for m in self.members])

    def forward(
        self,
        batch: dict[str, torch.Tensor],
        targets: torch.Tensor | None = None,
        pos_weight: float | None = None,
        objects: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """The members' mean logits (B,), and their BCE loss when targets are given."""
        logits = torch.stack(
            [
                m(batch, objects=None if objects is None else objects[i])[0]
                for i, m in enumerate(self.members)
            ]
        ).mean(0)
        return logits, None if targets is None else bce_loss(logits, targets, pos_weight)
