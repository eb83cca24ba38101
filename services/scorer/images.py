"""Image encoders behind one interface: crops (N, 3, H, W) in [0, 1] -> (N, out_dim).

Pretrained CLIP weights cannot be obtained here, so the default is a small CNN trained end
to end. A frozen pretrained encoder can replace it by registering a builder in
`ENCODERS` that returns an `nn.Module` with an `out_dim` attribute.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from torch import nn

from services.renderer import BACKGROUND


class SmallCNN(nn.Module):
    """Four stride-2 3x3 conv blocks (BatchNorm-free: GroupNorm) and global average pooling."""

    def __init__(self, channels: tuple[int, ...] = (32, 64, 96, 128)) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        c_in = 3
        for c in channels:
            layers += [
                nn.Conv2d(c_in, c, 3, stride=2, padding=1),
                nn.GroupNorm(min(8, c), c),
                nn.ReLU(inplace=True),
            ]
            c_in = c
        self.net = nn.Sequential(*layers)
        self.out_dim = c_in
        self.register_buffer("background", torch.tensor(BACKGROUND, dtype=torch.float32) / 255.0)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        # centre on the background colour so an empty crop is all zeros
        x = (x - self.background.view(1, 3, 1, 1)) * 4.0
        return self.net(x).mean(dim=(2, 3))


ENCODERS: dict[str, Callable[..., nn.Module]] = {"cnn": SmallCNN}


def build_image_encoder(name: str, channels: tuple[int, ...]) -> nn.Module:
    if name not in ENCODERS:
        raise ValueError(f"unknown image encoder {name!r}; known: {sorted(ENCODERS)}")
    return ENCODERS[name](channels) if name == "cnn" else ENCODERS[name]()
