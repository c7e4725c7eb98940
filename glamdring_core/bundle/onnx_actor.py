"""The shipped actor run without torch: ``policy.onnx`` through onnxruntime, observation → action in [−1, 1].
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from glamdring_core.bundle.artefacts import check_onnx, onnx_session


def onnx_actions(path: Path, obs):
    """Run the exported actor with onnxruntime (used by tests and by users without torch)."""
    import onnxruntime as ort  # deferred: onnxruntime (running the actor)

    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    return sess.run(["action"], {"obs": np.asarray(obs, dtype=np.float32)})[0]



class OnnxActor:
    """The bundle's ``policy.onnx`` behind SB3's ``predict`` interface: ``predict(obs) -> (actions in [−1, 1], None)``.

    ``glamdring evaluate DIR`` evaluates a bundle through this actor and :class:`Controller` acts through it, so the
    two run the very same arithmetic (onnxruntime on the CPU, one row per call)."""

    def __init__(self, path: str | Path, obs_dim: int | None = None, action_dim: int | None = None) -> None:
        """``obs_dim``/``action_dim`` given: the file must be an actor of those sizes
        (:func:`glamdring_core.bundle.artefacts.check_onnx`) before onnxruntime reads it."""

        self.path = Path(path)
        if obs_dim is not None and action_dim is not None:
            check_onnx(self.path, int(obs_dim), int(action_dim))
        self.session = onnx_session(self.path)

    def predict(self, obs: np.ndarray, deterministic: bool = True) -> tuple[np.ndarray, None]:
        """Deterministic actions for a batch of observations (rows evaluated one at a time)."""
        x = np.asarray(obs, dtype=np.float32).reshape(-1, np.shape(obs)[-1])
        rows = [self.session.run(["action"], {"obs": x[i:i + 1]})[0][0] for i in range(x.shape[0])]
        return np.clip(np.asarray(rows, dtype=np.float64), -1.0, 1.0), None
