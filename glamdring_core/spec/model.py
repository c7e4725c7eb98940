"""The synthesis specification's data: the frozen attrs classes of a validated spec, one per TOML table.

:class:`Spec` holds a :class:`TaskSpec`, :class:`CatalogSpec`, :class:`SearchSpec`, :class:`BodySpec`,
:class:`ControllerSpec` and :class:`TrainingSpec`; every field has its default and its reason here. Reading and
validating a spec file is :mod:`glamdring_core.spec.loader`.
"""

from __future__ import annotations

from typing import Any

import attrs

from glamdring_core.env.gaits import initial_phases
from glamdring_core.robot.design import Body
from glamdring_core.sim.terrain import Terrain
from glamdring_core.spec.presets import PRESETS, TrainingConfig


@attrs.frozen
class TaskSpec:
    """What the robot must do. Velocities in m/s, payload in kg, power in W."""

    v_min: float = 0.3
    """Lower end of the forward-velocity band (m/s); the paper's experiments use 0.3."""
    v_max: float = 2.0
    """Upper end of the forward-velocity band (m/s)."""
    payload: float | None = None
    """Payload carried at the trunk centre (kg). Mutually exclusive with ``payload_fraction``."""
    payload_fraction: float | None = None
    """Payload as a fraction of ``body.nominal_mass`` (0.5 = the paper's +50 %)."""
    p_max: float = 100.0
    """Per-actuator time-averaged electrical power budget (W). The paper gives no default; 100 W is a loose budget
    that a walking gait of a ~20 kg quadruped meets (≈ 6–25 W per actuator in docs/calibration.md); 40 W is the paper's
    tight setting."""
    objective: str = "cot"
    """Registered design objective ranking feasible designs; built in: ``speed`` (max v̄), ``cot`` (min CoT, the
    paper's default) or ``payload`` (max payload margin)."""
    nominal_mass: float = 19.67
    max_cost_usd: float | None = None
    """Upper bound on the motors' cost (USD, all 12 motors); None = no bound. Applied where motors are chosen."""
    terrain: str = "flat"
    """The ground of training and evaluation (:mod:`glamdring_core.sim.terrain`): ``flat`` (the paper's plane),
    ``rough`` (a random heightfield of ``terrain_rms`` and ``terrain_wavelength``) or ``slope`` (``terrain_slope``
    degrees uphill)."""
    terrain_rms: float = 0.02
    """RMS height (m) of ``rough`` ground (:attr:`glamdring_core.sim.terrain.Terrain.rms`)."""
    terrain_wavelength: float = 0.5
    """Feature length (m) of ``rough`` ground (:attr:`glamdring_core.sim.terrain.Terrain.wavelength`)."""
    terrain_slope: float = 5.0
    """Grade (degrees) of ``slope`` ground."""
    terrain_seed: int = 0
    """Seed of the ``rough`` surface (one ground for every search seed)."""
    robustness: float | None = None
    """Robust feasibility (ours; the paper judges one nominal rollout): a refined design is feasible only when at
    least this fraction of its randomised episodes (``TrainingConfig.verify_episodes`` of them,
    :mod:`glamdring_core.verify.robustness`) meets every check of the spec; None or 0: the nominal verdict alone."""

    engines: tuple[str, ...] = attrs.field(default=("mujoco", "pybullet"), converter=tuple)
    """The simulator engines a chosen design must walk in (ours; the paper uses one): the run judges candidates in
    its backend, and a refined design is chosen only when every other engine of this list also finds it feasible
    with its motors and within 15 % of its velocity (:mod:`glamdring_core.verify.engines`); both by default, since a
    gait found in one contact model alone is a bet on it. ``["mujoco"]``: the run's engine alone."""

    @property
    def ground(self) -> Any:
        """The :class:`~glamdring_core.sim.terrain.Terrain` of the spec, None on flat ground."""

        if self.terrain == "flat":
            return None
        return Terrain(self.terrain, rms=self.terrain_rms, wavelength=self.terrain_wavelength,
                       slope=self.terrain_slope, seed=self.terrain_seed)

    @property
    def payload_mass(self) -> float:
        """The payload in kg, resolved from ``payload`` or ``payload_fraction`` (0 when neither is given)."""
        if self.payload is not None:
            return float(self.payload)
        if self.payload_fraction is not None:
            return float(self.payload_fraction) * self.nominal_mass
        return 0.0


@attrs.frozen
class CatalogSpec:
    """Which actuator catalogue to draw motors from."""

    name: str = "default"
    """A registered catalogue name (``glamdring catalog list``) or a path to a catalogue TOML file."""
    margin: float = 0.15
    """Safety margin on the torque–speed envelope: the paper's 15 %."""
    excursion_seconds: float = 0.0
    """Tolerance for brief excursions outside the peak envelope (ours; the paper checks every sample): a torque
    counts as an operating point only when it is held longer than this (s). 0: every control-rate sample, the
    paper's rule (:func:`glamdring_core.evaluation.rollouts.sustained_points`)."""


@attrs.frozen
class SearchSpec:
    """The morphology search (Algorithm 1 lines 2–5)."""

    k: int | None = None
    """Number of sampled variants K (TOML key ``K``). ``None`` → the preset's K (32 for standard/paper, as the paper)."""
    group_size: int = 4
    """Variants per training group g_s (the paper: 4)."""
    seed: int = 0
    """Seed of the sampler and of training."""
    sampler: str = "lhs"
    """Registered morphology sampler (``lhs`` = the paper's Latin hypercube)."""
    executor: str | None = None
    """Executor plugin of the group trainings (``local``, ``ray`` or a plugin's); None → ``ray`` when
    ``ray_address`` is set, else ``local``. ``glamdring run --executor`` overrides it."""
    ray_address: str | None = None
    """Ray cluster the ``ray`` executor joins: ``auto``, ``HOST:PORT`` (the head's GCS port) or ``ray://HOST:PORT``
    (docs/distributed.md); None → ``$RAY_ADDRESS``, else a Ray started on this machine for the run.
    ``--ray-address`` overrides it. Part of the spec (and so of the run's fingerprint): prefer the command line or
    ``RAY_ADDRESS`` for a cluster whose address changes between runs."""
    ray_cpus_per_task: float | None = None
    """CPUs Ray reserves for one group training (torch gets as many threads, at least 1); None → 1."""
    reselect: bool = True
    """As-built re-ranking before Refine (ours; the paper ranks on the training-time evaluation, which every variant
    runs with the catalogue's strongest motor): each feasible variant is rebuilt with its *assigned* motors, its
    group policy evaluated on it zero-shot, and the variants feasible as built are refined in the order of the
    objective on those metrics (the rest after them). ``false`` is the paper's order. On by default because the
    assigned motors are lighter than the strongest one and can change a design's electrical CoT several-fold."""
    screen: int | None = None
    """Bodies screened zero-shot with the init policy before any training (ours, docs/synthesis.md § design search):
    N bodies spread over the admissible box, each priced with every catalogue motor set, and the K best (spread
    apart) become the trained variants, built with their chosen motors. ``None`` → the preset's; 0 = the paper's
    pipeline (K Latin-hypercube bodies trained on the strongest motor)."""
    assignment: str = "objective"
    """How motors are chosen: ``objective`` (ours: the motor set the objective scores best, cost breaking ties;
    :mod:`glamdring_core.judge.motor_sets`) or ``cheapest`` (the paper's: per joint type the cheapest covering motor)."""
    finalists: int = 3
    """Design search: how many of the trained candidates, best first as built, are fine-tuned as built (Refine) before
    the best is chosen; three keeps Refine under a minute per finalist on 2 cores while a training outlier cannot
    decide the answer."""
    replicas: int = 2
    """Design search: how many times each candidate body is trained (ours; the paper trains each variant once). The
    K trained variants are K // replicas bodies, each trained ``replicas`` times in groups that differ only in their
    training seed; a body is ranked on the median of its replicas' scores as built (a second training reproduces a
    median, not a lucky best) and its best replica is refined and shipped. Two keeps the cost of training K
    variants while every finalist's CoT comes with a second training (docs/synthesis.md § replicas). 1 = every
    variant a distinct body. The paper's pipeline (``screen = 0``) ignores it."""
    checkpoint: str = "variant"
    """Design search: whose checkpoint drives a trained candidate. ``variant`` (ours): checkpoint selection also keeps
    each candidate's own best checkpoint, and the candidate is judged and refined with it, since the design is one
    body, not the group's mean; ``group``: every candidate of a group uses the group's selected checkpoint (the
    paper's one policy per group). The paper's pipeline (``screen = 0``) always uses the group's."""
    pipeline: str | None = None
    """The method (:mod:`glamdring_core.spec.pipeline`): ``glamdring`` (None, the default: the design search and the
    CPU recipe) or ``paper`` (Algorithm 1 as written: no screen, the cheapest covering motors, the paper's order,
    bounded increments from scratch, no thermal check, one engine; the settings it fixes are refused if the spec
    sets them otherwise). ``glamdring run --pipeline`` overrides it."""

    @property
    def paper(self) -> bool:
        """Whether the run follows the paper's pipeline."""
        return self.pipeline == "paper"

    @property
    def thermal_check(self) -> bool:
        """Whether feasibility includes the continuous-duty (thermal) check: ours, so not in the paper's pipeline."""
        return not self.paper

    reward: str = "objective"
    """Design search: the training reward of the candidates. ``objective`` (ours): with the ``cot`` objective the power
    penalty's weight is :attr:`~glamdring_core.env.reward.RewardConfig.w_power_cot` instead of ``w_power``, so that
    inside the fully rewarded speed band the policy is paid for walking efficiently, which is what the objective
    ranks; other objectives keep ``w_power``. ``paper``: ``w_power`` always. The paper's pipeline (``screen = 0``)
    always uses ``w_power``."""


@attrs.frozen
class RobotSpec:
    """Which registered robot family the design space is made of (``glamdring_core.robot.family``)."""

    family: str = "quadruped"
    """Registered robot family (``quadruped`` = the paper's box-trunk quadruped, its trunk from ``[body]``;
    ``file`` = a quadruped read from ``path``)."""
    path: str | None = None
    """``file`` family: the robot's URDF or MJCF file, relative to the spec file's folder, or
    ``pybullet_data:<path>`` for a file that ships with PyBullet (e.g. ``pybullet_data:a1/a1.urdf``)."""
    thigh: str | None = None
    """``file`` family: a glob pattern naming each leg's thigh link (e.g. ``*_thigh``); default: common names."""
    calf: str | None = None
    """``file`` family: a glob pattern naming each leg's calf link (e.g. ``*_calf``); default: common names."""
    scale_min: float = 0.6
    """``file`` family: the smallest thigh or calf length, as a fraction of the file's own (the box's lower edge)."""
    scale_max: float = 1.5
    """``file`` family: the largest thigh or calf length, as a fraction of the file's own (the box's upper edge)."""
    own_motor_mass: tuple[tuple[str, float], ...] | None = attrs.field(
        default=None, converter=lambda v: None if v is None else tuple(sorted(dict(v).items())))
    """``file`` family: what the file's own motors weigh (kg per joint type: ``hip_roll``, ``hip_pitch``,
    ``knee``; a TOML table, kept as sorted pairs so the spec stays hashable), so that a chosen motor replaces the
    file's mass for mass; None: the file's motors stay in its links and the chosen motors' masses do not change the
    robot."""

    def to_table(self) -> dict[str, Any]:
        """The ``[robot]`` table of the spec: its set fields (``own_motor_mass`` as a table)."""
        out = {k: v for k, v in attrs.asdict(self).items() if v is not None}
        if self.own_motor_mass is not None:
            out["own_motor_mass"] = dict(self.own_motor_mass)
        return out


@attrs.frozen
class ControllerSpec:
    """Which registered controller family drives the joints."""

    name: str = "hopf"
    """Registered controller family (``hopf`` = the paper's Hopf CPG with the affine joint map)."""
    init_gait: str = "trot"
    """The phase pattern the controller's leg phase offsets start from (:func:`glamdring_core.env.gaits.initial_phases`):
    a canonical gait (``walk``, ``trot``, ``pace``, ``bound``) or ``random`` (each leg's phase behind the first
    drawn uniformly from the search seed). *Paper*: trot. The gait test starts from the others to tell a gait
    that emerges from one that is kept (docs/experiments.md)."""

    def initial_phases(self, seed: int) -> tuple[float, ...] | None:
        """Relative phases (cycles behind the first leg, one per leg) the controller starts from, or None for the
        controller's own start (the Hopf CPG's is trot, so a trot spec passes nothing)."""

        return None if self.init_gait == "trot" else initial_phases(self.init_gait, seed)


@attrs.frozen
class BodySpec:
    """The trunk: the paper's Go2-proportioned 0.72 × 0.18 × 0.22 m, ≈ 7 kg box."""

    length: float = 0.72
    width: float = 0.18
    height: float = 0.22
    mass: float = 7.0
    nominal_mass: float = 19.67
    """Nominal robot mass (kg) that ``task.payload_fraction`` refers to: the paper's 50 % payload is 9.83 kg."""

    def to_body(self) -> Body:
        """The trunk as :class:`~glamdring_core.robot.design.Body` (``nominal_mass`` is not part of the trunk)."""
        return Body(length=self.length, width=self.width, height=self.height, mass=self.mass)


@attrs.frozen
class TrainingSpec:
    """Training budget: a preset plus field overrides (see :class:`glamdring_core.spec.presets.TrainingConfig`)."""

    preset: str = "quick"
    overrides: dict = attrs.field(factory=dict)
    init: str = "prior"
    """Where each group's policy starts: ``prior`` (the shipped morphology-conditioned prior, used when the spec lies
    inside its trained ranges, else scratch with a note; :mod:`glamdring_core.training.prior`), ``scratch`` (the paper's
    from-scratch training) or a path to a ``glamdring pretrain`` output directory."""
    randomize: bool | None = None
    """Domain randomisation in training (:attr:`TrainingConfig.randomize`); None: the preset's (off)."""

    def resolve(self) -> TrainingConfig:
        """The preset's :class:`TrainingConfig` with the overrides (and ``randomize``) applied."""
        extra = {} if self.randomize is None else {"randomize": self.randomize}
        return attrs.evolve(PRESETS[self.preset], **{**self.overrides, **extra})


@attrs.frozen
class Spec:
    """A validated synthesis specification. ``source`` is the file it was read from."""

    task: TaskSpec = attrs.field(factory=TaskSpec)
    catalog: CatalogSpec = attrs.field(factory=CatalogSpec)
    search: SearchSpec = attrs.field(factory=SearchSpec)
    body: BodySpec = attrs.field(factory=BodySpec)
    controller: ControllerSpec = attrs.field(factory=ControllerSpec)
    training: TrainingSpec = attrs.field(factory=TrainingSpec)
    source: str = "<spec>"
    robot: RobotSpec = attrs.field(factory=RobotSpec)

    @property
    def k(self) -> int:
        """Resolved number of variants: ``[search] K`` or the preset's default."""
        return self.search.k if self.search.k is not None else self.training.resolve().k

    @property
    def screen(self) -> int:
        """Resolved screen size: ``[search] screen`` or the preset's default (0 = no screen)."""
        return self.search.screen if self.search.screen is not None else self.training.resolve().screen

    @property
    def training_config(self) -> TrainingConfig:
        return self.training.resolve()

    def to_dict(self) -> dict[str, Any]:
        """The resolved spec as plain data (written to ``result.json`` and ``spec.resolved.toml``)."""
        return {
            "source": self.source,
            "task": {**attrs.asdict(self.task), "payload_mass": self.task.payload_mass},
            "catalog": attrs.asdict(self.catalog),
            "search": {**{k: v for k, v in attrs.asdict(self.search).items() if k != "pipeline" or v is not None},
                       "K": self.k, "screen": self.screen},
            "body": attrs.asdict(self.body),
            "controller": attrs.asdict(self.controller),
            "robot": self.robot.to_table(),
            "training": {"preset": self.training.preset, "init": self.training.init,
                         **attrs.asdict(self.training_config)},
        }
