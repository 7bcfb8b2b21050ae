"""SeerNet: a fully connected embedding with ReLU, an LSTM or GRU, and a linear layer to
logits at every time step (the paper's Fig. 5).

The network takes raw physical features in the dataset's units. Normalisation is inside it,
so that the exported model needs nothing beside it: ``s`` and ``d`` are first taken
relative to the window's first frame (the reference line is arbitrary; the motion is what
matters, and this makes the model exactly invariant to offsets in them) and given a second
channel with their change per frame; then every channel is standardised with statistics
from the training split, stored as buffers.
"""

from __future__ import annotations

import torch
from torch import nn

RELATIVE_FEATURES = ("s", "d", "x", "y")  # positions: only their change within a window counts


class FeatureNormalizer(nn.Module):
    """Raw features (B, T, F) to standardised inputs (B, T, F + R).

    Each position feature (``s``, ``d``, ``x``, ``y``: R of them) gives two channels: its
    value relative to the window's first frame, and its change since the previous frame.
    The second makes speed and lateral velocity plain to see (their change, acceleration),
    which a position on a scale of tens of metres hides. Other features pass as they are.
    """

    def __init__(self, features: list[str]) -> None:
        super().__init__()
        self.features = list(features)
        relative = [k for k, name in enumerate(features) if name in RELATIVE_FEATURES]
        self.register_buffer("relative_index", torch.tensor(relative, dtype=torch.long))
        mask = torch.zeros(len(features))
        mask[relative] = 1.0
        self.register_buffer("relative", mask)
        width = len(features) + len(relative)
        self.register_buffer("mean", torch.zeros(width))
        self.register_buffer("std", torch.ones(width))

    @property
    def width(self) -> int:
        return int(self.mean.numel())

    def channels(self, x: torch.Tensor) -> torch.Tensor:
        rel = x - x[:, :1, :] * self.relative
        moving = x.index_select(2, self.relative_index)
        step = torch.cat([torch.zeros_like(moving[:, :1]), moving[:, 1:] - moving[:, :-1]], dim=1)
        return torch.cat([rel, step], dim=2)

    @torch.no_grad()
    def fit(self, x: torch.Tensor) -> None:
        """Statistics of the channels over all frames of ``x`` (N, T, F)."""
        flat = self.channels(x).reshape(-1, self.width).double()
        self.mean.copy_(flat.mean(0).float())
        self.std.copy_(flat.std(0).clamp_min(1e-6).float())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return (self.channels(x) - self.mean) / self.std


class SeerNet(nn.Module):
    def __init__(
        self,
        features: list[str],
        num_classes: int,
        cell: str = "lstm",
        hidden_size: int = 128,
        embedding_size: int = 64,
        num_layers: int = 1,
        dropout: float = 0.0,
    ) -> None:
        super().__init__()
        if cell not in ("lstm", "gru"):
            raise ValueError(f"model.cell={cell!r} must be lstm or gru")
        self.features = list(features)
        self.num_classes = num_classes
        self.cell = cell
        self.normalizer = FeatureNormalizer(features)
        self.embedding = nn.Sequential(nn.Linear(self.normalizer.width, embedding_size), nn.ReLU())
        rnn = nn.LSTM if cell == "lstm" else nn.GRU
        self.rnn = rnn(
            embedding_size,
            hidden_size,
            num_layers=num_layers,
            batch_first=True,
            dropout=dropout if num_layers > 1 else 0.0,
        )
        self.dropout = nn.Dropout(dropout)
        self.head = nn.Linear(hidden_size, num_classes)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Logits (B, T, C) for raw features ``x`` (B, T, F)."""
        if x.dim() != 3 or x.shape[-1] != len(self.features):
            raise ValueError(
                f"expected input (batch, time, {len(self.features)} features: "
                f"{', '.join(self.features)}), got shape {list(x.shape)}"
            )
        h = self.embedding(self.normalizer(x))
        out, _ = self.rnn(h)
        return self.head(self.dropout(out))


class SeerEnsemble(nn.Module):
    """Several networks trained alike (the same data and settings, other seeds) as one
    model: the mean of their class probabilities, given as logits (its logarithm), so that
    the softmax of the output is that mean.

    Why: two trainings of realistic dataset A that score the same in the simulator raise
    threefold different false-alarm rates on real lane keeping (``docs/RESULTS.md``). What
    the simulator cannot tell apart is the training's own spread, and an average of several
    trainings has less of it (deep ensembles, Lakshminarayanan et al., 2017). The members
    share the input features, so the exported contract is unchanged."""

    def __init__(self, members: list[SeerNet]) -> None:
        super().__init__()
        if len(members) < 2:
            raise ValueError(f"an ensemble needs at least two members, got {len(members)}")
        first = members[0]
        for k, member in enumerate(members[1:], 1):
            if member.features != first.features or member.num_classes != first.num_classes:
                raise ValueError(
                    f"ensemble member {k} takes features {member.features} and gives "
                    f"{member.num_classes} classes; member 0 takes {first.features} and "
                    f"gives {first.num_classes}"
                )
        self.features = list(first.features)
        self.num_classes = first.num_classes
        self.members = nn.ModuleList(members)
        self.register_buffer("log_count", torch.tensor(float(len(members))).log())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Logits (B, T, C): the log of the members' mean probabilities."""
        log_probabilities = []
        for member in self.members:
            log_probabilities.append(torch.log_softmax(member(x), dim=-1))
        return torch.logsumexp(torch.stack(log_probabilities), dim=0) - self.log_count
