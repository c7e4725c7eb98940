"""Training presets: the compute budget of a synthesis (``smoke`` < ``quick`` < ``standard`` < ``paper``).

A preset fixes the PPO budget per group and the default number of variants K. The spec's ``[training]`` table picks a
preset and may override any field of :class:`TrainingConfig`; the CLI ``--preset`` overrides the spec.
"""

from __future__ import annotations

from typing import Any

import attrs


@attrs.frozen
class TrainingConfig:
    """PPO and rollout budget of one synthesis. Times in s, rates in 1/s."""

    total_timesteps: int
    """PPO env-steps per group (control steps summed over envs)."""
    n_envs: int
    """Parallel envs per group; they round-robin over the group's variants."""
    n_steps: int
    """Rollout length per env per PPO update (control steps)."""
    batch_size: int
    """PPO minibatch size (env-steps)."""
    n_epochs: int
    """PPO epochs per update."""
    k: int
    """Default number of sampled variants K when the spec does not set [search] K."""
    refine_timesteps: int
    """Warm-start fine-tuning steps of the selected design (Refine)."""
    screen: int = 0
    """Default ``[search] screen`` (bodies screened zero-shot before training); 0 = the paper's pipeline (the smoke
    and paper presets). quick screens 256 (about half a minute on 2 cores), standard 512 for its K = 32."""
    learning_rate: float = 3e-4
    """Adam learning rate (SB3 default)."""
    gamma: float = 0.995
    """Discount per control step: 0.995 at 100 Hz is a 2 s horizon, long enough to value a fall that is the delayed
    result of a slow parameter drift."""
    gae_lambda: float = 0.95
    """GAE λ (SB3 default)."""
    clip_range: float = 0.2
    """PPO clip range (SB3 default)."""
    ent_coef: float = 0.0
    """Entropy bonus; 0 as in legged-locomotion PPO recipes."""
    log_std_init: float = -2.0
    """Initial log std of the Gaussian policy (−2: σ ≈ 0.14). With incremental actions the noise integrates and
    random-walks the CPG parameters, so the noise must be small for a group to learn to stay up (docs/env.md). The
    CPU presets use −1.6 (σ ≈ 0.2) with the ``target`` action mode, where the noise does not integrate
    (:data:`CPU_RECIPE`)."""
    net_arch: tuple[int, ...] = attrs.field(default=(128, 128), converter=tuple)
    """Hidden layer sizes of actor and critic MLPs."""
    episode_seconds: float = 20.0
    """Training episode length (s) before time-out: twice the 10 s evaluation, so a gait that holds for the evaluation
    has been trained beyond it."""
    eval_seconds: float = 10.0
    """Evaluation rollout length after settling (s)."""
    settle_seconds: float = 1.0
    """Settling period excluded from evaluation metrics (s)."""
    physics_dt: float = 0.005
    """Physics timestep (s); 2 substeps per 10 ms control step."""
    control_dt: float = 0.01
    """Control period (s): the paper's CPG runs at 100 Hz."""
    normalize_reward: bool = True
    """Scale rewards by a running std of the discounted return (SB3 VecNormalize, rewards only; observations are not
    normalised, so a policy needs no statistics at inference). On because unscaled returns (≈ 10² at γ = 0.995) make
    value losses that dominate PPO's shared gradient-norm clip."""
    action_mode: str = attrs.field(default="increment", validator=attrs.validators.in_(("increment", "target")))
    """How the policy's action moves the CPG parameters: ``increment`` (the paper's bounded increments) or ``target``
    (the action names a target that a bounded increment moves toward; ours, docs/cpg.md)."""
    max_grad_norm: float = 0.5
    """Gradient-norm clip of the PPO update (SB3 default 0.5; legged-locomotion recipes use 1.0)."""
    desired_kl: float | None = None
    """Adaptive learning rate on a KL target (legged-locomotion PPO, rsl_rl's rule): after each update the rate is
    divided by 1.5 when the mean approximate KL exceeds 2× this value and multiplied by 1.5 when it is below half of
    it, within [1e-5, 1e-2]. None keeps the fixed ``learning_rate``."""
    select_every: int = 25
    """Checkpoint selection: every this many PPO updates (after ``select_after`` of training) the current policy is
    evaluated deterministically on every variant of the group, exactly as the final evaluation does, and kept as
    ``best.safetensors`` when it scores better (docs/synthesis.md § checkpoint selection). 0 turns selection off:
    the last policy is the result."""
    select_after: float = 0.3
    """Fraction of training before checkpoint selection starts: the constraint weights ramp over the first half, and
    early policies are never the best."""
    anneal_after: float = 1.0
    """Exploration annealing (ours; the paper is silent): from this fraction of training on, the policy's log std is
    capped by a line falling from ``log_std_init`` to ``log_std_final`` at the end of training, so late training
    collects episodes nearer the deterministic gait that evaluation and selection judge. 1.0 turns it off (the
    paper's PPO)."""
    lr_final_fraction: float = 1.0
    """Learning-rate annealing (ours, with ``anneal_after``): from ``anneal_after`` of training the Adam rate falls
    linearly from ``learning_rate`` to this fraction of it at the end, so the late policy stops drifting into
    cycles of pushing for speed and falling. 1.0 keeps the rate constant (SB3's default); the CPU presets use 0.1
    (:data:`CPU_RECIPE`). Ignored when ``desired_kl`` sets an adaptive rate."""
    log_std_final: float = -2.3
    """Cap on the log std at the end of training when ``anneal_after`` < 1 (−2.3: σ ≈ 0.1, half the CPU recipe's
    initial 0.2). The CPU presets use −3.0 (σ ≈ 0.05) together with ``lr_final_fraction`` = 0.1
    (:data:`CPU_RECIPE`)."""
    refine_schedule: str = attrs.field(default="auto",
                                       validator=attrs.validators.in_(("auto", "continue", "restart")))
    """How a warm-start fine-tuning (Refine) schedules its training (ours; the paper is silent). ``"continue"``: it
    goes on in the state the group's training ended in — the annealed learning rate and exploration cap, the
    return statistics of that training — so a converged gait is polished on its body rather than shaken loose by a
    ten times larger step and a reset return scale. ``"restart"``: the learning rate and exploration cap run their
    schedules again from the start over ``refine_timesteps``, as a fresh training would. ``"auto"`` (default):
    ``"continue"`` in a design search, whose candidates were already trained with the motors they are refined on,
    ``"restart"`` in the paper's pipeline (``screen = 0``), where Refine moves a policy trained on the nominal
    motors onto lighter assigned ones (docs/synthesis.md measures both)."""
    verify_episodes: int = 16
    """Randomised episodes of the chosen design's verification (:mod:`glamdring_core.verify.verification`,
    docs/robustness.md): 16 resolve a success rate to ±0.12 (one standard error at 0.5) for about a minute on one
    core; 0 keeps only the simulated payload margin."""
    randomize: bool = False
    """Domain randomisation in training (``[training] randomize``, ours; the paper trains on nominal worlds): every
    training episode draws the PD-gain factor, the action latency, the observation noise and the pushes of
    :class:`glamdring_core.verify.robustness.RandomizationRanges`, as the randomised evaluation does, so the policy meets
    the shoves it is judged under. Off by default: the paper's training (docs/robustness.md measures both)."""
    torch_threads: int = 1
    """torch intra-op threads per training worker; 1, because the workers already run in parallel on the cores."""


CPU_RECIPE: dict[str, Any] = {"action_mode": "target", "log_std_init": -1.6, "anneal_after": 0.6,
                               "log_std_final": -3.0, "lr_final_fraction": 0.1}
"""What the CPU presets (smoke, quick, standard) change from the paper-faithful :class:`TrainingConfig` defaults:

* ``action_mode = "target"``: the action names a target that a bounded increment moves toward, so exploration noise
  does not integrate into the CPG parameters;
* ``log_std_init = −1.6`` (σ ≈ 0.2): enough exploration once the noise no longer integrates;
* ``anneal_after = 0.6``, ``log_std_final = −3.0``, ``lr_final_fraction = 0.1``: over the last 40 % of training σ
  falls to ≈ 0.05 *and* the learning rate to a tenth, so the policy converges onto the deterministic gait that
  evaluation and selection judge instead of chasing speed into falls; shrinking either alone leaves late falls.

The comparison of these settings with the paper's is in ``docs/env.md``."""

PRESETS: dict[str, TrainingConfig] = {
    # Tests: the whole pipeline in well under a minute; numbers are not meaningful.
    "smoke": TrainingConfig(
        total_timesteps=2048, n_envs=8, n_steps=64, batch_size=256, n_epochs=1, k=4, refine_timesteps=512,
        eval_seconds=2.0, settle_seconds=0.5, episode_seconds=4.0, verify_episodes=4, **CPU_RECIPE,
    ),
    # README main job: a real, small synthesis that ends in a walking design in ≤ 10 min on 2 CPU cores, with
    # CPU_RECIPE (the ``paper`` preset keeps the paper's increments). Its PPO batch (64 envs × 64 steps, 3 epochs of
    # 4 minibatches) keeps the update's share of the time below the env's on 2 cores without losing feasible designs
    # (docs/performance.md).
    "quick": TrainingConfig(
        total_timesteps=4_000_000, n_envs=64, n_steps=64, batch_size=1024, n_epochs=3, k=8, refine_timesteps=300_000,
        screen=256, **CPU_RECIPE,
    ),
    # K = 32 in groups of 4: about an hour on 2 cores.
    "standard": TrainingConfig(
        total_timesteps=4_000_000, n_envs=32, n_steps=128, batch_size=1024, n_epochs=5, k=32, refine_timesteps=500_000,
        screen=512, **CPU_RECIPE,
    ),
    # The paper's budget (GPU-scale; days on a CPU) and the paper's incremental actions.
    "paper": TrainingConfig(
        total_timesteps=20_000_000, n_envs=64, n_steps=256, batch_size=4096, n_epochs=5, k=32, refine_timesteps=2_000_000,
    ),
}

