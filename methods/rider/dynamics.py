"""D_v, the dynamics inference network: (z, a) -> Gaussian over the next z.

A GRU cell is the update: its hidden state is read from z (so D_v stays Markov in z, and
imagination can start from any encoded frame), its input is the normalised action. With
`cfg.dynamics_residual` its output is the change of z, added to z.
"""

from __future__ import annotations

import torch
from torch import nn

from .config import RiderConfig
from .latent import Gaussian, GaussianLayer

ACTION_DIM = 2  # (v, omega), normalised to [-1, 1] by the robot's limits


class DynamicsInference(nn.Module):
    def __init__(self, cfg: RiderConfig) -> None:
        super().__init__()
        self.to_hidden = nn.Sequential(nn.Linear(cfg.latent_dim, cfg.gru_hidden), nn.Tanh())
        self.action_in = nn.Sequential(nn.Linear(ACTION_DIM + cfg.latent_dim, 64), nn.ELU())
        self.cell = nn.GRUCell(64, cfg.gru_hidden)
        self.out = nn.Sequential(nn.Linear(cfg.gru_hidden, cfg.gru_hidden), nn.LayerNorm(cfg.gru_hidden),
                                 nn.ELU())
        # D_v starts wide (uncertain): a narrow untrained prior makes the first KL huge, and its
        # posterior side then collapses z before the heads have put anything in it.
        self.to_latent = GaussianLayer(cfg.gru_hidden, cfg.latent_dim, cfg.min_std, cfg.max_std,
                                       init_std_logit=0.0)
        self.residual = cfg.dynamics_residual

    def forward(self, z: torch.Tensor, action: torch.Tensor) -> Gaussian:
        """z (..., q), action (..., 2) normalised -> Gaussian over z one control step later."""
        lead = z.shape[:-1]  # GRUCell takes (N, features): flatten any leading dims
        inp = self.action_in(torch.cat([action, z], dim=-1)).reshape(-1, self.cell.input_size)
        hidden = self.cell(inp, self.to_hidden(z).reshape(-1, self.cell.hidden_size))
        out = self.to_latent(self.out(hidden.reshape(*lead, -1)))
        return Gaussian(z + out.mean, out.std) if self.residual else out
