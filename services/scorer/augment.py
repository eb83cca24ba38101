"""Training-time image augmentation with plain torch ops (no torchvision).

The paper's list: random crops (scale), rotations, shifts, colour jitter, blur and
greyscale. Geometric changes are one random affine warp per image (grid_sample); pixels
warped in from outside the crop get the renderer's background colour. Every draw uses the
given torch.Generator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F

from services.renderer import BACKGROUND


@dataclass(frozen=True)
class Augment:
    max_rotation_deg: float = 15.0
    min_scale: float = 0.85  # zoom in: a random crop of 85-100% of the side
    max_shift: float = 0.08  # fraction of the half-width
    brightness: float = 0.2
    contrast: float = 0.2
    saturation: float = 0.2
    blur_p: float = 0.2
    grey_p: float = 0.1

    def __call__(self, x: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """x: (N, 3, H, W) float in [0, 1]; returns an augmented copy."""
        n = x.shape[0]
        if n == 0:
            return x
        dev = x.device

        def u(lo: float, hi: float, *shape: int) -> torch.Tensor:
            r = torch.rand(n, *shape, generator=generator).to(dev)
            return lo + (hi - lo) * r

        bg = torch.tensor(BACKGROUND, dtype=x.dtype, device=dev).view(1, 3, 1, 1) / 255.0
        angle = u(-1, 1) * math.radians(self.max_rotation_deg)
        scale = u(self.min_scale, 1.0)
        cos, sin = torch.cos(angle) * scale, torch.sin(angle) * scale
        tx, ty = u(-self.max_shift, self.max_shift), u(-self.max_shift, self.max_shift)
        theta = torch.stack([torch.stack([cos, -sin, tx], -1), torch.stack([sin, cos, ty], -1)], 1)
        grid = F.affine_grid(theta, list(x.shape), align_corners=False)
        x = F.grid_sample(x - bg, grid, padding_mode="zeros", align_corners=False) + bg
        # colour jitter
        x = x * u(1 - self.brightness, 1 + self.brightness, 1, 1, 1)
        mean = x.mean(dim=(1, 2, 3), keepdim=True)
        x = (x - mean) * u(1 - self.contrast, 1 + self.contrast, 1, 1, 1) + mean
        grey = (0.299 * x[:, 0] + 0.587 * x[:, 1] + 0.114 * x[:, 2]).unsqueeze(1)
        x = (x - grey) * u(1 - self.saturation, 1 + self.saturation, 1, 1, 1) + grey
        # greyscale
        to_grey = (u(0, 1) < self.grey_p).view(n, 1, 1, 1)
        x = torch.where(to_grey, grey.expand_as(x), x)
        # blur: 3x3 binomial kernel on a random subset
        kernel = torch.tensor([1.0, 2.0, 1.0], device=dev)
        kernel = (kernel[:, None] * kernel[None, :]) / 16.0
        kernel = kernel.expand(3, 1, 3, 3).contiguous()
        blurred = F.conv2d(F.pad(x, (1, 1, 1, 1), mode="replicate"), kernel, groups=3)
        do_blur = (u(0, 1) < self.blur_p).view(n, 1, 1, 1)
        x = torch.where(do_blur, blurred, x)
        return x.clamp(0.0, 1.0)
