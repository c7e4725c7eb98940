"""The morphology-conditioned prior policy: pretraining over the whole design box, and starting synthesis from it.

The paper trains one policy per group of four *because of GPU memory*; on a CPU nothing stops us from training one
policy over the whole admissible link box first and fine-tuning it per group (amortised co-design: Bohlinger &
Peters 2026; Belmonte-Baeza et al. 2022). ``glamdring pretrain`` (:func:`pretrain`) trains the same controller,
observation and action as synthesis over bodies drawn across the box of the default spec:

* **Bodies.** Training runs in rounds of :func:`updates_per_round` PPO updates (a little over one training episode
  per env); each round draws a fresh set of
  ``n_envs`` bodies (a Latin hypercube over the link box, seeded by the round, admissibility rules as synthesis) with
  a payload drawn uniformly in [0, :data:`PAYLOAD_FRACTION_MAX`] × the nominal mass (unobserved: the policy must
  be robust to it), each with its own TunePD gains and stance. One env per body.
* **Task.** The reward's velocity band and power budget are *fixed* to the default spec's (0.3–2.0 m/s, 100 W per
  actuator) and recorded in ``prior.json``; a spec with another band fine-tunes from the prior all the same.
* **Output.** ``policy.safetensors`` + ``policy.json`` (with the ``observation_bounds`` the link lengths were
  normalised over), ``prior.json`` (:class:`PriorRanges`, steps, seed, wall time, versions, command),
  ``training.json``/``training.png`` (the learning diagnostics) and ``tb/``. Checkpoints after every update; a rerun
  into the same ``--out`` resumes.

Synthesis starts from a prior with ``[training] init`` / ``--init`` (:func:`resolve_init`): ``prior`` (default) uses
the prior shipped in ``glamdring_core/priors/default`` when the spec lies inside its ranges (same trunk, catalogue,
controller, action mode, network and control/physics periods; link box and payload inside the trained ones),
otherwise says why and trains from scratch; ``scratch`` is the paper's mode; a path names a pretrain output (which
must be compatible: an error otherwise).
"""

from __future__ import annotations

import math
import time
from importlib import resources
from pathlib import Path
from typing import Any

import attrs
import numpy as np
from stable_baselines3.common.utils import set_random_seed

from glamdring_core.actuators.catalog import catalog_digest, load_catalog
from glamdring_core.base.atomic_io import RunLock, check_out_path, clean_json, read_json, refuse_nul, write_json
from glamdring_core.base.errors import BundleError, GlamdringError
from glamdring_core.base.provenance import provenance
from glamdring_core.base.schemas import PRETRAIN_SETTINGS, PRIOR
from glamdring_core.bundle.manifest import verify_bundle, write_manifest
from glamdring_core.bundle.policy_meta import CHECKPOINT_META, CHECKPOINT_WEIGHTS, read_policy_meta
from glamdring_core.env.reward import Band, RewardConfig
from glamdring_core.env.vec_env import EnvConfig
from glamdring_core.extend import registry as plugins
from glamdring_core.robot.design import Morphology, nominal_actuators
from glamdring_core.robot.family import family_for
from glamdring_core.spec.loader import bundled_spec, load_spec
from glamdring_core.training.callbacks import training_callbacks
from glamdring_core.training.group_job import GroupJob, make_env
from glamdring_core.training.group_training import read_training_log
from glamdring_core.training.log import TRAINING_LOG, TrainingLog, plot_training
from glamdring_core.training.policy_files import load_policy, load_weights_into, restore_return_stats, save_policy
from glamdring_core.training.ppo import make_ppo, set_torch_threads, wrap_for_training

PRIOR_FILE = "prior.json"
#: The artefacts of a pretrain output, verified against its manifest on every read (:func:`load_prior`).
PRIOR_ARTEFACTS = ("prior.json", "policy.json", "policy.safetensors")
#: Fraction of the nominal robot mass up to which pretraining draws the payload (the paper's +50 % experiment).
PAYLOAD_FRACTION_MAX = 0.5
#: Control steps per env per round of bodies: 2048 × 10 ms = 20.48 s, just over one 20 s training episode, so an
#: env that does not fall reaches its time-out on every body (with half of it, 10.24 s, no episode could end but by a
#: fall). A round is :func:`updates_per_round` PPO updates: 16 with the shipped prior's 128-step rollouts (16 × 32
#: envs × 128 steps ≈ 65k env-steps per body set; rebuilding 32 MuJoCo models and their PD gains costs ≈ 0.3 s),
#: 32 with the quick preset's 64-step rollouts.
ROUND_CONTROL_STEPS = 2048


def updates_per_round(n_steps: int) -> int:
    """PPO updates per round of bodies for rollouts of ``n_steps`` control steps (≥ :data:`ROUND_CONTROL_STEPS`)."""
    return max(1, math.ceil(ROUND_CONTROL_STEPS / int(n_steps)))
#: Seed-stream offset of the body draws (independent of the PPO seed).
BODY_SEED_OFFSET = 7919


def shipped_prior_dir() -> Path:
    """Directory of the prior shipped with the package (``glamdring_core/priors/default``)."""
    return Path(str(resources.files("glamdring_core") / "priors" / "default"))


@attrs.frozen
class PriorRanges:
    """What a prior was trained on, i.e. where it may be used. Lengths in m, masses in kg, speeds m/s, power W."""

    upper: tuple[float, float]
    lower: tuple[float, float]
    payload: tuple[float, float]
    v_min: float
    v_max: float
    p_max: float
    body: dict[str, float]
    catalog: str
    catalog_digest: str
    controller: str
    action_mode: str
    net_arch: tuple[int, ...]
    physics_dt: float
    control_dt: float
    robot_family: str = "quadruped"
    """The robot family the prior's bodies were built by (a prior record without it: the built-in quadruped)."""

    def to_dict(self) -> dict[str, Any]:
        d = attrs.asdict(self)
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}

    @classmethod
    def from_dict(cls, d: Any, source: str) -> PriorRanges:
        try:
            return cls(upper=(float(d["upper"][0]), float(d["upper"][1])),
                       lower=(float(d["lower"][0]), float(d["lower"][1])),
                       payload=(float(d["payload"][0]), float(d["payload"][1])), v_min=float(d["v_min"]),
                       v_max=float(d["v_max"]), p_max=float(d["p_max"]),
                       body={k: float(v) for k, v in d["body"].items()}, catalog=str(d["catalog"]),
                       catalog_digest=str(d["catalog_digest"]), controller=str(d["controller"]),
                       action_mode=str(d["action_mode"]), net_arch=tuple(int(x) for x in d["net_arch"]),
                       physics_dt=float(d["physics_dt"]), control_dt=float(d["control_dt"]),
                       robot_family=str(d.get("robot_family", "quadruped")))
        except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
            raise BundleError(f"{source}: malformed prior ranges ({exc!r})"[:300]) from None


@attrs.frozen
class Prior:
    """A loaded pretrain output: its directory (with ``policy.safetensors``/``policy.json``) and what it covers."""

    directory: Path
    ranges: PriorRanges
    record: dict[str, Any]

    @property
    def observation_bounds(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """The link box the prior's link-length observation is normalised over (m)."""
        return (self.ranges.upper, self.ranges.lower)


def load_prior(directory: str | Path) -> Prior:
    """A pretrain output directory (``prior.json`` + policy files), checked (:class:`BundleError` otherwise)."""

    refuse_nul(directory, "prior directory")
    d = Path(directory)
    if not d.is_dir():
        raise BundleError(f"{d}: not a glamdring pretrain output (no such directory)")
    verify_bundle(d, PRIOR_ARTEFACTS)
    record = read_json(d / PRIOR_FILE, PRIOR)
    ranges = PriorRanges.from_dict(record["ranges"], str(d / PRIOR_FILE))
    for name, (lo, hi) in (("upper", ranges.upper), ("lower", ranges.lower), ("payload", ranges.payload)):
        if not lo <= hi:
            raise BundleError(f"{d / PRIOR_FILE}: ranges.{name} = [{lo}, {hi}]: the low end must not exceed the high end")
    _, meta = load_policy(d)  # the weights must load, be finite and match their metadata
    if list(meta["net_arch"]) != list(ranges.net_arch):
        raise BundleError(f"{d / PRIOR_FILE}: ranges.net_arch {list(ranges.net_arch)} ≠ policy.json net_arch "
                          f"{meta['net_arch']}")
    return Prior(d, ranges, record)


def _close(a: float, b: float, rel: float = 1e-6) -> bool:
    return abs(a - b) <= rel * max(1.0, abs(a), abs(b))


def incompatibilities(prior: Prior, spec: Any, bounds: Any) -> list[str]:
    """Why ``prior`` cannot start a synthesis of ``spec`` whose link box is ``bounds`` (empty: it can)."""

    r, why = prior.ranges, []
    family = getattr(getattr(spec, "robot", None), "family", "quadruped")
    if family != r.robot_family:
        why.append(f"robot family {family!r} ≠ {r.robot_family!r} of the prior")
    body = attrs.asdict(spec.body)
    for key, value in r.body.items():
        if key in body and not _close(float(body[key]), value):
            why.append(f"body.{key} = {body[key]} ≠ {value} of the prior")
    if catalog_digest(spec.catalog.name) != r.catalog_digest:
        why.append(f"catalogue {spec.catalog.name!r} differs from the prior's ({r.catalog})")
    tc = spec.training_config
    if spec.controller.name != r.controller:
        why.append(f"controller {spec.controller.name!r} ≠ {r.controller!r}")
    if tc.action_mode != r.action_mode:
        why.append(f"action_mode {tc.action_mode!r} ≠ {r.action_mode!r} of the prior")
    if tuple(tc.net_arch) != tuple(r.net_arch):
        why.append(f"net_arch {list(tc.net_arch)} ≠ {list(r.net_arch)}")
    if not (_close(tc.physics_dt, r.physics_dt) and _close(tc.control_dt, r.control_dt)):
        why.append("physics_dt/control_dt differ from the prior's")
    for name, box, trained in (("upper", bounds.upper, r.upper), ("lower", bounds.lower, r.lower)):
        if box[0] < trained[0] - 1e-6 or box[1] > trained[1] + 1e-6:
            why.append(f"link box {name} [{box[0]:.3f}, {box[1]:.3f}] m outside the prior's "
                       f"[{trained[0]:.3f}, {trained[1]:.3f}] m")
    payload = spec.task.payload_mass
    if not r.payload[0] - 1e-9 <= payload <= r.payload[1] + 1e-9:
        why.append(f"payload {payload:.2f} kg outside the prior's [{r.payload[0]:.2f}, {r.payload[1]:.2f}] kg")
    return why


@attrs.frozen
class InitChoice:
    """How a synthesis' group policies start: ``mode`` (``prior`` | ``scratch``), the prior used, and why."""

    mode: str
    prior: Prior | None
    note: str

    def to_dict(self) -> dict[str, Any]:
        return {"mode": self.mode, "source": None if self.prior is None else str(self.prior.directory),
                "steps": None if self.prior is None else self.prior.record.get("steps"), "note": self.note}


def resolve_init(spec: Any, bounds: Any) -> InitChoice:
    """The initial policy of ``spec``'s group trainings (see the module docstring)."""
    init = spec.training.init
    if init == "scratch":
        return InitChoice("scratch", None, "training from scratch ([training] init = \"scratch\")")
    explicit = init != "prior"
    directory = Path(init) if explicit else shipped_prior_dir()
    if not explicit and not (directory / PRIOR_FILE).exists():
        return InitChoice("scratch", None, "no prior is shipped with this installation; training from scratch")
    try:
        prior = load_prior(directory)
    except BundleError as exc:
        if explicit:
            raise GlamdringError(f"--init {init}: {exc}") from None
        return InitChoice("scratch", None, f"the shipped prior does not load ({exc}); training from scratch")
    why = incompatibilities(prior, spec, bounds)
    if why:
        if explicit:
            raise GlamdringError(f"--init {init}: the prior does not cover this spec: " + "; ".join(why))
        return InitChoice("scratch", None, "the shipped prior does not cover this spec (" + "; ".join(why)
                          + "); training from scratch")
    label = "the shipped prior" if not explicit else f"the prior in {directory}"
    return InitChoice("prior", prior, f"every group fine-tunes from {label} ({prior.record.get('steps'):,} "
                      "pretraining steps)")


# ------------------------------------------------------------------------------------------------------------------
# pretraining
# ------------------------------------------------------------------------------------------------------------------


def prior_spec() -> Any:
    """The spec whose trunk, catalogue, task and training settings a pretrain uses: the bundled default spec."""

    return load_spec(bundled_spec("default"))


def round_bodies(spec: Any, bounds: Any, n: int, seed: int, round_index: int) -> tuple[tuple, list[float]]:
    """The ``n`` robots (and their payloads, kg) of one pretraining round: a Latin hypercube over ``bounds``, each
    body built as synthesis builds a variant (nominal motors, TunePD gains, stance pose)."""

    body_seed = int(seed) * 1000 + BODY_SEED_OFFSET + int(round_index)
    family = family_for(spec.robot, spec.source)
    morphs = plugins.registry("sampler").get("lhs")(bounds, n, body_seed, family.rules)
    rng = np.random.default_rng([int(seed), int(round_index), BODY_SEED_OFFSET])
    payloads = rng.uniform(0.0, PAYLOAD_FRACTION_MAX * spec.body.nominal_mass, size=n)
    acts = nominal_actuators(family.joint_types, spec.catalog.name)
    b = spec.body
    trunk = b.to_body()
    robots = []
    for m, p in zip(morphs, payloads, strict=True):
        morph = Morphology(float(m.l_upper), float(m.l_lower))
        pose = family.stance(morph)
        gains = family.tune_pd(morph, float(p), trunk, {j: float(acts[j].mass) for j in family.joint_types})
        robots.append(family.build(morph, trunk, acts, float(p), gains, pose.as_tuple()))
    return tuple(robots), [float(p) for p in payloads]


def pretrain(out: str | Path, steps: int, seed: int = 0, progress: bool = True,
             command: str | None = None) -> dict[str, Any]:
    """Train a prior into ``out`` (see the module docstring); resumes from ``out``'s checkpoint. Returns the
    ``prior.json`` record."""


    if isinstance(steps, bool) or not isinstance(steps, int) or not 1 <= steps <= 10**9:
        raise GlamdringError(f"--steps {steps}: allowed an integer in [1, 1e9]")
    out = check_out_path(out)
    spec = prior_spec()
    cfg = attrs.evolve(spec.training_config, total_timesteps=int(steps), select_every=0)
    with RunLock(out):
        fp_path = out / "pretrain.json"
        settings = clean_json({"steps": int(steps), "seed": int(seed), "spec": spec.to_dict()["training"]})
        if fp_path.exists() and read_json(fp_path, PRETRAIN_SETTINGS) != settings:
            raise GlamdringError(f"{out}: holds a pretrain with other settings; use another --out or delete it")
        write_json(fp_path, settings)
        b = spec.body
        box = family_for(spec.robot, spec.source).link_bounds(b.to_body(), load_catalog(spec.catalog.name), 0.0)
        bounds = ((float(box.upper[0]), float(box.upper[1])), (float(box.lower[0]), float(box.lower[1])))
        t = spec.task
        ranges = PriorRanges(upper=bounds[0], lower=bounds[1],
                             payload=(0.0, PAYLOAD_FRACTION_MAX * spec.body.nominal_mass), v_min=t.v_min,
                             v_max=t.v_max, p_max=t.p_max, body=attrs.asdict(spec.body), catalog=spec.catalog.name,
                             catalog_digest=catalog_digest(spec.catalog.name), controller=spec.controller.name,
                             action_mode=cfg.action_mode, net_arch=tuple(cfg.net_arch), physics_dt=cfg.physics_dt,
                             control_dt=cfg.control_dt)
        if (out / PRIOR_FILE).exists():
            load_prior(out)  # a finished output: its manifest, prior.json and weights must check out
            return read_json(out / PRIOR_FILE, PRIOR)
        set_torch_threads(cfg.torch_threads)
        set_random_seed(seed)
        round_steps = updates_per_round(cfg.n_steps) * cfg.n_envs * cfg.n_steps
        rounds = math.ceil(steps / round_steps)

        def job_for(r: int) -> GroupJob:
            robots, _ = round_bodies(spec, box, cfg.n_envs, seed, r)
            return GroupJob(group=0, robots=robots, band=Band(t.v_min, t.v_max, t.p_max), cfg=cfg,
                            reward=RewardConfig(), out_dir=str(out), seed=int(seed) * 1000 + r, bounds=bounds,
                            env=EnvConfig(controller=spec.controller.name,
                                          init_phases=spec.controller.initial_phases(seed)), progress=progress,
                            catalog=spec.catalog.name, margin=spec.catalog.margin, objective="speed")

        model, env, log, resumed = None, None, TrainingLog(cfg.n_envs), False
        started, wall0 = time.time(), 0.0
        if (out / CHECKPOINT_WEIGHTS).exists():
            meta = read_policy_meta(out, CHECKPOINT_META)
            resumed = True
            done = int(meta.get("num_timesteps", 0))
            if done > steps:
                raise BundleError(f"{out / CHECKPOINT_META}: num_timesteps = {done} exceeds the pretrain's --steps "
                                  f"{steps}; delete the checkpoint to start over")
        first = 0
        if resumed:
            first = min(int(meta.get("num_timesteps", 0)) // round_steps, rounds - 1)  # the last round rebuilds the model
        for r in range(first, rounds):
            job = job_for(r)
            new_env = wrap_for_training(make_env(job), cfg)
            if model is None:
                model = make_ppo(new_env, cfg, int(seed), tensorboard_log=str(out / "tb"))
                if resumed:
                    load_weights_into(model.policy, out / CHECKPOINT_WEIGHTS)
                    model.num_timesteps = int(meta.get("num_timesteps", 0))
                    restore_return_stats(new_env, meta)
                    if (out / TRAINING_LOG).exists():
                        log = read_training_log(out / TRAINING_LOG, cfg.n_envs, model.num_timesteps)
                        wall0 = log.rows["wall_seconds"][-1] if log.rows["wall_seconds"] else 0.0
            else:
                old_rms = getattr(env, "ret_rms", None)
                if old_rms is not None:
                    new_env.ret_rms = old_rms
                model.set_env(new_env)
                if env is not None:
                    env.close()
            env = new_env
            todo = min((r + 1) * round_steps, steps) - model.num_timesteps
            if todo > 0:
                model.learn(total_timesteps=todo, callback=training_callbacks(job, steps, log, None, progress),
                            reset_num_timesteps=model.num_timesteps == 0, tb_log_name="ppo")
        assert model is not None and env is not None
        wall = wall0 + time.time() - started
        log.write(out)
        plot_training(out / "training.png", log.to_dict(), title="pretrained prior")
        save_policy(model, out, extra={"wall_seconds": wall, "total_timesteps": int(steps), "seed": int(seed),
                                       "action_mode": cfg.action_mode, "controller": spec.controller.name,
                                       "observation_bounds": [list(bounds[0]), list(bounds[1])]})
        env.close()
        record = {"ranges": ranges.to_dict(), "steps": int(steps), "seed": int(seed), "wall_seconds": wall,
                  "updates_per_round": updates_per_round(cfg.n_steps), "rounds": rounds, "command": command,
                  "final_fall_fraction": log.last_fraction_mean(), "provenance": provenance(wall)}
        write_json(out / PRIOR_FILE, record)

        write_manifest(out)  # last: prior.json and the policy files with their sizes and SHA-256
        return record
