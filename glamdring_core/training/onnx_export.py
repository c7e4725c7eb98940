"""Export the deterministic actor of an SB3 policy to ONNX (``policy.onnx``): observation → action in [−1, 1].

The graph is features → policy MLP → action mean → clip(−1, 1), exactly what ``policy.predict(obs,
deterministic=True)`` returns for a Box action space in [−1, 1]. Input ``obs`` (batch, obs_dim) float32, output
``action`` (batch, action_dim) float32.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import onnx
import torch

from glamdring_core.base.atomic_io import atomic_path


def export_actor(policy, path: Path, metadata: Mapping[str, Any] | None = None) -> Path:
    """Write ``policy``'s deterministic actor to ``path`` (ONNX opset 17); ``metadata`` (JSON-able values) is stored
    in the model's ``metadata_props`` as JSON strings, so the file says how to build its input."""

    class Actor(torch.nn.Module):
        def __init__(self, p) -> None:
            super().__init__()
            self.p = p

        def forward(self, obs: torch.Tensor) -> torch.Tensor:
            features = self.p.extract_features(obs, self.p.pi_features_extractor)
            latent = self.p.mlp_extractor.forward_actor(features)
            return torch.clamp(self.p.action_net(latent), -1.0, 1.0)

    actor = Actor(policy).eval()
    obs_dim = int(policy.observation_space.shape[0])
    dummy = torch.zeros(1, obs_dim, dtype=torch.float32)

    with atomic_path(path) as tmp, torch.no_grad():
        torch.onnx.export(actor, (dummy,), str(tmp), input_names=["obs"], output_names=["action"],
                          dynamic_axes={"obs": {0: "batch"}, "action": {0: "batch"}}, opset_version=17, dynamo=False)
        if metadata:

            model = onnx.load(str(tmp))
            for key, value in metadata.items():
                entry = model.metadata_props.add()
                entry.key, entry.value = str(key), json.dumps(value)
            onnx.save(model, str(tmp))
    return path


