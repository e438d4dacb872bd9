"""Small goal-conditioned Q-networks.

Input: the world observation with a one-hot of the conditioning subgoal appended.
Weights are initialised from an explicit ``torch.Generator`` so that a seed fixes them
(no global torch RNG).
"""

from __future__ import annotations

import math

import torch
from torch import nn


class GoalQNet(nn.Module):
    """MLP Q(obs, goal) -> one value per output (primitive action or option)."""

    def __init__(self, obs_dim: int, n_goals: int, n_out: int, hidden: tuple[int, ...],
                 generator: torch.Generator):
        super().__init__()
        self.n_goals = n_goals
        sizes = (obs_dim + n_goals,) + tuple(hidden) + (n_out,)
        layers: list[nn.Module] = []
        for k, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
            lin = nn.Linear(a, b)
            bound = 1.0 / math.sqrt(a)  # PyTorch's default fan-in bound, drawn from our generator
            with torch.no_grad():
                lin.weight.uniform_(-bound, bound, generator=generator)
                lin.bias.uniform_(-bound, bound, generator=generator)
            layers.append(lin)
            if k < len(sizes) - 2:
                layers.append(nn.ReLU())
        self.mlp = nn.Sequential(*layers)

    def forward(self, obs: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        onehot = torch.nn.functional.one_hot(goal, self.n_goals).to(obs.dtype)
        return self.mlp(torch.cat([obs, onehot], dim=1))
