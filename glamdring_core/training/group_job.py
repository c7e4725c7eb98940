"""One group training's job description (:class:`GroupJob`), the training env it builds and the evaluation every
report of it uses.

A :class:`GroupJob` is picklable, so executors can ship it to a worker process.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import attrs

from glamdring_core.env.disturbance import RandomizationRanges
from glamdring_core.env.reward import Band, RewardConfig
from glamdring_core.env.vec_env import CPGVecEnv, EnvConfig
from glamdring_core.evaluation.rollouts import evaluate_variants
from glamdring_core.sim.backend import SimConfig
from glamdring_core.spec.presets import TrainingConfig

if TYPE_CHECKING:
    from glamdring_core.env.vec_env import EnvConfig

def variant_dir(out_dir: str | Path, variant: int) -> Path:
    """Where a group training keeps variant ``variant``'s own best checkpoint (``GroupJob.variant_ids``)."""
    return Path(out_dir) / f"variant_{variant:02d}"


def policy_extra(job: GroupJob) -> dict[str, Any]:
    """The metadata a deployable policy of ``job`` carries besides its architecture."""
    start = {} if job.env.init_phases is None else {"init_phases": list(job.env.init_phases)}
    return {"group": job.group, "action_mode": job.cfg.action_mode, "controller": job.env.controller, **start,
            "init": job.init_dir,
            "observation_bounds": None if job.bounds is None else [list(b) for b in job.bounds]}


def _env_config():
    """The default :class:`~glamdring_core.env.vec_env.EnvConfig`, imported on first use: the env module imports SB3, and
    reading a job's policy metadata must not."""

    return EnvConfig()


@attrs.frozen
class GroupJob:
    """Everything one group training needs (picklable, so executors can ship it to a worker process)."""

    group: int
    robots: tuple
    band: Band
    cfg: TrainingConfig
    reward: RewardConfig
    out_dir: str
    seed: int
    backend: str = "mujoco"
    bounds: tuple | None = None
    env: EnvConfig = attrs.field(factory=lambda: _env_config())
    progress: bool = True
    catalog: str = "default"
    """Actuator catalogue (registered name or TOML path) that checkpoint selection checks motor coverage against."""
    margin: float = 0.15
    """Torque–speed envelope margin of the coverage check."""
    excursion_seconds: float = 0.0
    """Envelope excursions this short (s) are not operating points (``[catalog] excursion_seconds``)."""
    objective: str = "speed"
    """Design objective that breaks ties in checkpoint selection (:mod:`glamdring_core.training.checkpoints`)."""
    thermal: bool = True
    """Whether checkpoint selection's feasibility includes the continuous-duty check (False: the paper's pipeline)."""
    init_dir: str | None = None
    """A directory with ``policy.safetensors``/``policy.json`` to start from (a prior, :mod:`glamdring_core.training.prior`);
    None: random initialisation (the paper's from-scratch training)."""
    resume_checkpoint: bool = False
    """Continue from ``checkpoint.safetensors`` when present (``glamdring train``); otherwise an unfinished group
    restarts from scratch so a resumed synthesis reproduces an uninterrupted one exactly."""
    terrain: Any = None
    """The ground (:class:`glamdring_core.sim.terrain.Terrain`) of training and every evaluation; None: flat."""
    variant_ids: tuple[int, ...] = ()
    """Global variant index of each robot. Non-empty: checkpoint selection also keeps each robot's own best checkpoint
    in :func:`variant_dir` (the design search's ``[search] checkpoint = "variant"``); empty: the group's only."""


def evaluate_job(job: GroupJob, policy) -> list:
    """The deterministic evaluation (``settle_seconds`` + ``eval_seconds``) of every robot of ``job`` under
    ``policy``, with the job's backend, seed, time steps and action mode: what synthesis, checkpoint selection and
    ``glamdring train`` all report, so they agree exactly."""

    return evaluate_variants(list(job.robots), policy, job.band, **job_evaluation_options(job))


def job_evaluation_options(job: GroupJob) -> dict[str, Any]:
    """The :func:`~glamdring_core.evaluation.rollouts.evaluate_variants` options of ``job``'s evaluation: its window,
    backend, link box, seed, time steps, action mode, controller and start pattern."""
    cfg = job.cfg
    return {"eval_seconds": cfg.eval_seconds, "settle_seconds": cfg.settle_seconds, "backend": job.backend,
            "bounds": job.bounds, "seed": job.seed, "physics_dt": cfg.physics_dt, "control_dt": cfg.control_dt,
            "action_mode": cfg.action_mode, "controller": job.env.controller, "init_phases": job.env.init_phases,
            "terrain": job.terrain, "excursion_seconds": job.excursion_seconds}



def evaluate_each(job: GroupJob, policy) -> list:
    """:func:`evaluate_job` of each robot of ``job`` on its own: bit for bit what a later evaluation of that robot
    alone (as built, revisited, refined) reports, which a batched policy forward pass is not — its last-bit
    differences grow over a 10 s walk into a ±3 % CoT difference."""
    return [evaluate_job(attrs.evolve(job, robots=(robot,), variant_ids=()), policy)[0] for robot in job.robots]

def make_env(job: GroupJob, n_envs: int | None = None, seed_offset: int = 0):
    """The training VecEnv of a job."""

    sim = SimConfig(physics_dt=job.cfg.physics_dt, control_dt=job.cfg.control_dt, terrain=job.terrain)
    return CPGVecEnv(list(job.robots), n_envs or job.cfg.n_envs, job.band, job.reward,
                     attrs.evolve(job.env, episode_seconds=job.cfg.episode_seconds, backend=job.backend,
                                  action_mode=job.cfg.action_mode,
                                  randomization=RandomizationRanges() if job.cfg.randomize else None), sim,
                     bounds=job.bounds, seed=job.seed + seed_offset)
