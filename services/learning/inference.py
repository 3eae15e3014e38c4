"""A registered model's forward pass for serving: one frozen TorchScript graph per sequence length.

A ranking is one small forward pass (100 sequences of a few tasks), where the Python of ``nn.Module``
calls is a large part of the cost. Freezing a traced graph removes it and gives the eager pass's outputs
(to the bit, on the CPU). A trace fixes what Python computed from the data, which here is the number of
rows kept (the longest sequence of the batch), so there is one graph per such length, traced the first
time a batch of that length arrives; the batch size stays free.

TorchScript is deprecated from torch 2.13 (the pinned release) in favour of ``torch.export`` and
``torch.compile``; on this network an exported program ran slower than the eager pass and not to the
bit, and compiling takes tens of seconds per shape. The eager network stays the reference: tests hold
the graphs to it.
"""

from __future__ import annotations

import threading
import warnings

import torch
from torch import Tensor

from services.learning.model import Architecture, MakespanModel, kept_rows


class FrozenModel:
    """Calls like the model it wraps (``x`` B×8×N_f, ``padding`` B×8 → B outputs); safe to share between
    threads."""

    def __init__(self, net: MakespanModel) -> None:
        self.net = net.eval()
        self._graphs: dict[int, torch.jit.ScriptModule] = {}
        self._lock = threading.Lock()

    @property
    def arch(self) -> Architecture:
        return self.net.arch

    @property
    def y_max(self) -> Tensor:
        return self.net.y_max

    def __call__(self, x: Tensor, padding: Tensor) -> Tensor:
        length = kept_rows(padding)
        x, padding = x[:, :length], padding[:, :length]
        graph = self._graphs.get(length) or self._trace(length, x, padding)
        out: Tensor = graph(x, padding)
        return out

    def _trace(self, length: int, x: Tensor, padding: Tensor) -> torch.jit.ScriptModule:
        with self._lock:
            graph = self._graphs.get(length)
            if graph is None:
                with torch.no_grad(), warnings.catch_warnings():
                    # the kept length is the one Python value the trace fixes, as intended; the
                    # deprecation is the one the module docstring weighs
                    warnings.simplefilter("ignore", torch.jit.TracerWarning)
                    warnings.simplefilter("ignore", DeprecationWarning)
                    traced = torch.jit.trace(self.net, (x, padding), check_trace=False)
                    graph = torch.jit.freeze(traced)
                self._graphs[length] = graph
            return graph
