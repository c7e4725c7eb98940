"""The paper's numbers and the experiments' constants (each one the paper states, or a documented choice)."""

from __future__ import annotations

import attrs

ABLATION_SPECS: tuple[str, ...] = ("default", "payload50", "power40w")
"""The bundled specs of the paper's Table "Ablation": default, +50 % payload (9.83 kg), 40 W per actuator."""
SPEC_LABELS = {"default": "default", "payload50": "+50% payload", "power40w": "40 W"}
METHODS: tuple[str, ...] = ("glamdring", "go2_own_motor", "go2_glamdring_motor")
METHOD_LABELS = {"glamdring": "GLAMDRING (co-design)", "go2_own_motor": "Go2 + own motor",
                 "go2_glamdring_motor": "Go2 + GLAMDRING's motor"}
GO2_LINK_LENGTH = 0.219
"""Thigh = calf length (m) of the fixed-geometry baselines: the paper's scaling of Go2's 0.213 m to our trunk."""
GO2_MOTOR = "GO-M8010-6"
"""Go2's own motor, put on every joint of baseline (b)."""
BASELINE_SEED_OFFSET = 900
"""Training seed of a baseline = spec seed · 1000 + 900 (groups use + 0…K/g_s − 1, Refine + 500 + c): disjoint
from the synthesis' own seeds, and the same for (b) and (c) so the two baselines differ only in their motors."""
TRAIN_PAYLOAD_FRACTIONS: tuple[float, ...] = (0.0, 0.25, 0.5)
"""Training payloads of the payload test, as fractions of ``body.nominal_mass`` (paper: 0, 4.92, 9.83 kg)."""
EVAL_PAYLOAD_FRACTIONS: tuple[float, ...] = (0.0, 0.25, 0.5, 0.75, 1.0, 1.15)
"""Zero-shot evaluation payloads (paper: 0, 4.92, 9.83, 14.75, 19.67, 22.62 kg)."""
PAYLOAD_SPEC = "default"
"""The spec whose band and power budget the payload test checks (the paper's v_min = 0.3 m/s default)."""
FAIL_MARKS = {"too_slow": "†", "too_fast": "†", "power": "‡", "envelope": "§", "fell": "*"}
"""CoT cell marks: † velocity band and ‡ power are the paper's; § (a motor envelope does not cover the logged
operating points) and * (fell during the evaluation) are ours — the paper's table has no such cells."""
VELOCITY_POWER_CHECKS = frozenset({"fell", "too_slow", "too_fast", "power"})
"""Checks behind "passes velocity+power": upright, velocity band, per-actuator power."""
RANDOM_BASELINE_SAMPLES = 100_000
"""Monte-Carlo samples of the random-phase baseline distance (its standard error is ≈ 3·10⁻⁴ cycles)."""

# The paper's numbers, for the side-by-side columns (Table "Ablation", five seeds each):
# spec → method → (v mean, v std, CoT mean, CoT std, CoT mark); None where the paper prints NA.
PAPER_ABLATION: dict[str, dict[str, tuple[float, float, float | None, float | None, str]]] = {
    "default": {"glamdring": (0.729, 0.044, 0.398, 0.016, ""), "go2_own_motor": (1.751, 0.207, None, None, "‡"),
                "go2_glamdring_motor": (0.290, 0.041, 1.344, 0.032, "")},
    "payload50": {"glamdring": (0.858, 0.027, 0.238, 0.009, ""), "go2_own_motor": (0.693, 0.027, 0.269, 0.036, ""),
                  "go2_glamdring_motor": (0.676, 0.049, 0.289, 0.025, "")},
    "power40w": {"glamdring": (4.32, 2.74, 0.172, 0.079, ""), "go2_own_motor": (0.028, 0.009, None, None, "†"),
                 "go2_glamdring_motor": (0.050, 0.024, None, None, "†")},
}
PAPER_PAYLOAD_115 = (3, 32)
"""The paper's count: 3/32 zero-payload-trained variants stay actuator-feasible at 115 % payload."""
# Table "Best match converged phase patterns": (gait, B|W, l_u, l_l, v̄, distance, φ_0j in rad).
PAPER_GAITS: tuple[tuple[str, str, float, float, float, float, tuple[float, ...]], ...] = (
    ("walk", "B", 0.468, 0.434, 1.116, 0.0504, (0, -3.10, -1.51, 1.88)),
    ("walk", "W", 0.524, 0.537, 0.315, 0.1470, (0, -2.53, -1.51, 0.88)),
    ("trot", "B", 0.373, 0.303, 0.555, 0.0040, (0, -3.14, -3.14, 0.03)),
    ("trot", "W", 0.417, 0.451, 0.686, 0.1789, (0, -2.80, -2.69, 0.97)),
    ("pace", "B", 0.538, 0.448, 0.823, 0.0145, (0, -3.14, 0.09, 3.13)),
    ("pace", "W", 0.531, 0.529, 0.613, 0.1095, (0, -2.73, -0.53, 3.01)),
    ("bound", "B", 0.538, 0.448, 1.186, 0.0026, (0, 0.01, -3.14, 3.13)),
    ("bound", "W", 0.427, 0.506, 0.724, 0.1251, (0, -0.57, -3.14, 2.61)),
)
PAPER_RANDOM_BASELINE = 0.25
"""The paper's quoted random-phase baseline distance (cycles)."""


@attrs.frozen
class GaitSetting:
    """One training of the gait test: a task (``v_min`` m/s, ``p_max`` W on the default spec), the start pattern of
    the CPG's phases, where the policy starts (``prior`` | ``scratch``), the seed, and either the paper's K
    Latin-hypercube bodies (``links`` None) or one fixed body (thigh, calf) in m."""

    name: str
    v_min: float
    p_max: float
    init_gait: str = "trot"
    init: str = "prior"
    seed: int = 0
    links: tuple[float, float] | None = None


GAIT_SWEEP_K = 4
"""Bodies per gait-test setting (one training group of the paper's g_s = 4): 15 settings fit an hour on 2 cores."""
PAPER_GAIT_PAIR = (0.538, 0.448)
"""The body (thigh, calf in m) of the paper's Pace B and Bound B rows: one body that paced at 0.823 m/s and bounded
at 1.186 m/s, so two velocity constraints on it test whether the band, not the body, picks the gait."""
GAIT_SWEEP: tuple[GaitSetting, ...] = (
    *(GaitSetting(f"v{v:g}_p{p:g}", v, p) for v in (0.3, 0.6, 1.0) for p in (40.0, 100.0)),
    GaitSetting("pair_v0.8", 0.8, 100.0, links=PAPER_GAIT_PAIR),
    GaitSetting("pair_v1.2", 1.2, 100.0, links=PAPER_GAIT_PAIR),
    GaitSetting("v0.3_p100_scratch", 0.3, 100.0, init="scratch"),
    GaitSetting("v1_p40_scratch", 1.0, 40.0, init="scratch"),
    GaitSetting("random_s0", 0.3, 100.0, init_gait="random", seed=0),
    GaitSetting("random_s1", 0.3, 100.0, init_gait="random", seed=1),
    GaitSetting("random_scratch_s0", 0.3, 100.0, init_gait="random", init="scratch"),
    GaitSetting("pace_start", 0.3, 100.0, init_gait="pace"),
    GaitSetting("bound_start", 0.3, 100.0, init_gait="bound"),
)
"""The gait test (ours; the paper reports the gaits of its runs without a control): the paper's spec sweep
v_min ∈ {0.3, 0.6, 1.0} m/s × P_max ∈ {40, 100} W from the prior, the paper's body pair at two velocity
constraints, two of the sweep from scratch, and the controls — random start phases (from the prior and from
scratch) and pace and bound starts — that tell a gait that emerges from a start that is kept."""
