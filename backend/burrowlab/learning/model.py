"""The paper's height model: Conv1d over time → ReLU → MaxPool1d → Dropout → stacked LSTM → Linear.

Input: (batch, time, 10) normalised motor angles in ``MOTOR_NAMES`` order; output: (batch, time) normalised
height of the middle sensor, one per step. The convolution and the max-pool are causal (each output sees only
the present and the past), so the height at step t never depends on commands after t: the planner appends one
command at a time and needs exactly that. Pure torch: no database, web or hardware imports.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional

from burrowlab.learning.config import HeightModelConfig

N_INPUTS = 10

__all__ = ["HeightModel", "HeightModelConfig"]


class HeightModel(nn.Module):
    def __init__(self, config: HeightModelConfig | None = None) -> None:
        super().__init__()
        self.config = config or HeightModelConfig()
        c = self.config
        self.conv = nn.Conv1d(N_INPUTS, c.conv_channels, kernel_size=c.kernel_size)
        self.dropout = nn.Dropout(c.dropout)
        self.lstm = nn.LSTM(
            c.conv_channels,
            c.lstm_hidden,
            num_layers=c.lstm_layers,
            batch_first=True,
            dropout=c.dropout if c.lstm_layers > 1 else 0.0,
        )
        self.head = nn.Linear(c.lstm_hidden, 1)

    def features(self, x: torch.Tensor) -> torch.Tensor:
        """Causal conv → ReLU → max-pool → dropout: (batch, time, 10) → (batch, time, channels)."""
        c = self.config
        z = functional.pad(x.transpose(1, 2), (c.kernel_size - 1, 0))
        z = torch.relu(self.conv(z))
        z = functional.pad(z, (c.pool_size - 1, 0), value=float("-inf"))
        z = functional.max_pool1d(z, kernel_size=c.pool_size, stride=1)
        return self.dropout(z.transpose(1, 2))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out, _ = self.lstm(self.features(x))
        return self.head(out).squeeze(-1)
