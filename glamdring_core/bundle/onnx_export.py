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

import numpy as np


def export_actor(policy, path: Path, metadata: Mapping[str, Any] | None = None) -> Path:
    """Write ``policy``'s deterministic actor to ``path`` (ONNX opset 17); ``metadata`` (JSON-able values) is stored
    in the model's ``metadata_props`` as JSON strings, so the file says how to build its input."""
    import torch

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
    from glamdring_core.base.atomic_io import atomic_path

    with atomic_path(path) as tmp, torch.no_grad():
        torch.onnx.export(actor, (dummy,), str(tmp), input_names=["obs"], output_names=["action"],
                          dynamic_axes={"obs": {0: "batch"}, "action": {0: "batch"}}, opset_version=17, dynamo=False)
        if metadata:
            import onnx

            model = onnx.load(str(tmp))
            for key, value in metadata.items():
                entry = model.metadata_props.add()
                entry.key, entry.value = str(key), json.dumps(value)
            onnx.save(model, str(tmp))
    return path


def onnx_actions(path: Path, obs):
    """Run the exported actor with onnxruntime (used by tests and by users without torch)."""
    import onnxruntime as ort

    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    return sess.run(["action"], {"obs": np.asarray(obs, dtype=np.float32)})[0]


class OnnxActor:
    """The bundle's ``policy.onnx`` behind SB3's ``predict`` interface: ``predict(obs) -> (actions in [−1, 1], None)``.

    ``glamdring evaluate DIR`` evaluates a bundle through this actor and :class:`Controller` acts through it, so the
    two run the very same arithmetic (onnxruntime on the CPU, one row per call)."""

    def __init__(self, path: str | Path, obs_dim: int | None = None, action_dim: int | None = None) -> None:
        """``obs_dim``/``action_dim`` given: the file must be an actor of those sizes
        (:func:`glamdring_core.bundle.artefacts.check_onnx`) before onnxruntime reads it."""
        from glamdring_core.bundle.artefacts import check_onnx, onnx_session

        self.path = Path(path)
        if obs_dim is not None and action_dim is not None:
            check_onnx(self.path, int(obs_dim), int(action_dim))
        self.session = onnx_session(self.path)

    def predict(self, obs: np.ndarray, deterministic: bool = True) -> tuple[np.ndarray, None]:
        """Deterministic actions for a batch of observations (rows evaluated one at a time)."""
        x = np.asarray(obs, dtype=np.float32).reshape(-1, np.shape(obs)[-1])
        rows = [self.session.run(["action"], {"obs": x[i:i + 1]})[0][0] for i in range(x.shape[0])]
        return np.clip(np.asarray(rows, dtype=np.float64), -1.0, 1.0), None
