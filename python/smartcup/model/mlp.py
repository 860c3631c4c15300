"""The float MLP in torch: n gauge pressures (n = 4 in the paper) -> 16 -> 32 -> 16 (ReLU) -> head.

The input standardisation ((g - mean) / std, from the training split) is part of
the module as buffers, so the torch module, the model file, the ONNX graph and the
numpy reference (:func:`smartcup.model.modelfile.forward_numpy`) all take raw gauge Pa.

Heads (see docs/model-file.md):
- ``sincos`` (default): 2 outputs (cos phi, sin phi), phi = atan2(out1, out0);
- ``sigmoid360``: the lab's head, 1 output, phi = 360 * sigmoid(out0).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
import torch
from torch import nn

from smartcup.model.modelfile import DEFAULT_HIDDEN, HEADS, MLPModel


class SmartcupMLP(nn.Module):
    def __init__(
        self,
        hidden: Sequence[int] = DEFAULT_HIDDEN,
        head: str = "sincos",
        inputs: int = 4,
        mean: Sequence[float] | None = None,
        std: Sequence[float] | None = None,
    ) -> None:
        super().__init__()
        if head not in HEADS:
            raise ValueError(f"unknown head {head!r}")
        self.head = head
        self.hidden = [int(h) for h in hidden]
        self.inputs = int(inputs)
        dims = [self.inputs, *self.hidden, HEADS[head]]
        self.linears = nn.ModuleList(nn.Linear(a, b) for a, b in itertools.pairwise(dims))
        m = torch.zeros(inputs) if mean is None else torch.as_tensor(mean, dtype=torch.float32)
        s = torch.ones(inputs) if std is None else torch.as_tensor(std, dtype=torch.float32)
        self.register_buffer("mean", m.clone())
        self.register_buffer("std", s.clone())

    def forward(self, gauge_pa: torch.Tensor) -> torch.Tensor:
        """Head outputs (N, 2) or (N, 1) from gauge pressures in Pa (N, n chambers)."""
        a = (gauge_pa - self.mean) / self.std
        last = len(self.linears) - 1
        for i, lin in enumerate(self.linears):
            a = lin(a)
            if i != last:
                a = torch.relu(a)
        return a

    def hidden_activations(self, gauge_pa: torch.Tensor) -> list[torch.Tensor]:
        """Post-ReLU activations of every hidden layer (for calibration)."""
        a = (gauge_pa - self.mean) / self.std
        out = []
        for lin in self.linears[:-1]:
            a = torch.relu(lin(a))
            out.append(a)
        return out


def head_to_deg_torch(head: str, out: torch.Tensor) -> torch.Tensor:
    """Yaw in degrees [0, 360) from head outputs (float tensor)."""
    if head == "sincos":
        phi = torch.rad2deg(torch.atan2(out[:, 1], out[:, 0]))
    else:
        phi = 360.0 * torch.sigmoid(out[:, 0])
    phi = torch.remainder(phi, 360.0)
    return torch.where(phi >= 360.0, phi - 360.0, phi)


def to_torch(model: MLPModel) -> SmartcupMLP:
    """A torch module with exactly the model file's float32 parameters."""
    net = SmartcupMLP(model.hidden, model.head, model.inputs, model.mean, model.std)
    with torch.no_grad():
        for lin, (w, b) in zip(net.linears, model.layers, strict=False):
            lin.weight.copy_(torch.from_numpy(np.ascontiguousarray(w, dtype=np.float32)))
            lin.bias.copy_(torch.from_numpy(np.ascontiguousarray(b, dtype=np.float32)))
    net.eval()
    return net


def layers_from_torch(net: SmartcupMLP) -> list[tuple[np.ndarray, np.ndarray]]:
    return [
        (
            lin.weight.detach().cpu().numpy().astype(np.float32).copy(),
            lin.bias.detach().cpu().numpy().astype(np.float32).copy(),
        )
        for lin in net.linears
    ]
