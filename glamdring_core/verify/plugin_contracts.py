"""The contract checks every registered plugin must pass, one per plugin kind.

``tests/test_contracts.py`` runs the ``check_*`` function of each kind over every registered plugin of that kind
(simulators, controllers, robot families, samplers, objectives, catalogues, executors), so an entry-point
plugin is held to exactly what the built-ins are. Each check raises ``AssertionError`` naming the violated clause;
the contracts themselves are the Protocols of :mod:`glamdring_core.extend.contracts` and the layer modules.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np

from glamdring_core.actuators.catalog import load_catalog, no_load_check
from glamdring_core.base.layout import JointLayout
from glamdring_core.env.controller import Controller
from glamdring_core.extend.contracts import ControllerFactory, ExecutorFactory, Objective, Sampler, SimulatorFactory
from glamdring_core.extend.registry import registry
from glamdring_core.robot.design import Body, Morphology, nominal_actuators
from glamdring_core.robot.family import CONFIGURE_HOOK, DEFAULT_FAMILY, RobotFamily, default_layout
from glamdring_core.sim.backend import SimConfig, robots_layout


def check_simulator(factory: SimulatorFactory, robots: Sequence[Any], seconds: float = 0.5) -> None:
    """Build a batch, reset, hold the stance for ``seconds`` and check shapes, dtypes and finiteness (joint arrays
    ``(n, n_joints)`` and foot contacts ``(n, n_legs)`` of the robots' joint layout)."""
    layout = robots_layout(robots)
    sim = factory(list(robots), SimConfig(), 0)
    try:
        n, nj = len(robots), layout.n_joints
        for attr in ("n_envs", "state", "reset", "step", "set_gains", "close"):
            assert hasattr(sim, attr), f"backend lacks {attr!r}"
        assert sim.n_envs == n, f"n_envs {sim.n_envs} ≠ {n} robots"
        st = sim.reset()
        target = np.stack([np.asarray(r.q_stance(), dtype=np.float64) for r in robots])
        for _ in range(max(1, int(seconds / sim.sim_config.control_dt))):
            st = sim.step(target)
        shapes: list[tuple[str, tuple[int, ...]]] = [
            ("q", (n, nj)), ("qd", (n, nj)), ("tau", (n, nj)), ("power", (n, nj)),
            ("base_pos", (n, 3)), ("base_lin_vel", (n, 3)), ("projected_gravity", (n, 3))]
        for name, shape in shapes:
            a = np.asarray(getattr(st, name))
            assert a.shape == shape, f"state.{name} has shape {a.shape}, expected {shape}"
            assert np.all(np.isfinite(a)), f"state.{name} is not finite after holding the stance"
        flags: list[tuple[str, tuple[int, ...]]] = [("foot_contact", (n, layout.n_legs)), ("fallen", (n,))]
        for name, shape in flags:
            a = np.asarray(getattr(st, name))
            assert a.shape == shape and a.dtype == bool, f"state.{name}: expected bool {shape}"
    finally:
        sim.close()



def check_controller_factory(factory: ControllerFactory, n: int = 3) -> None:
    """Build a controller for ``n`` envs around a mid-range stance and run :func:`check_controller` on it."""
    stance = np.tile([0.0, 0.8, -1.5], (n, 1))
    low, high = np.tile([-0.8, -1.5, -2.7], (n, 1)), np.tile([0.8, 3.4, -0.8], (n, 1))
    ctrl = factory(n, stance, low, high)
    check_controller(ctrl)



def check_sampler(sampler: Sampler, k: int = 8) -> None:
    """Sample ``k`` bodies from the default box twice: inside the box, admissible, deterministic per seed."""
    family = registry("robot").get(DEFAULT_FAMILY)  # the box and rules of the default robot family
    bounds = family.link_bounds(Body(), load_catalog("default"), 0.0)
    first = [tuple(map(float, p)) for p in sampler(bounds, k, 0, family.rules)]
    again = [tuple(map(float, p)) for p in sampler(bounds, k, 0, family.rules)]
    assert len(first) == k, f"sampler returned {len(first)} bodies, expected {k}"
    assert first == again, "sampler is not deterministic for a seed"
    pts = np.array(first)
    assert np.all(pts >= bounds.lo - 1e-12) and np.all(pts <= bounds.hi + 1e-12), "a sample lies outside the bounds"
    assert np.all(family.admissible(pts[:, 0], pts[:, 1])), "a sample is not admissible"



def sample_metrics() -> list[dict[str, Any]]:
    """A few plausible :class:`ObjectiveMetrics` (and one degenerate) for contract checks."""
    base = {"velocity": 0.6, "cot": 1.2, "upright": True, "in_band": True, "payload_margin": 3.0,
            "max_actuator_power": 20.0, "motor_cost": 1200.0, "total_mass": 15.0}
    return [base, {**base, "velocity": 0.9, "cot": 0.8, "motor_cost": 2400.0},
            {**base, "velocity": 0.0, "cot": None, "upright": False, "in_band": False, "payload_margin": None,
             "motor_cost": None}]



def check_objective(objective: Any) -> None:
    """Name, direction and a score that is a finite float or None for plausible and degenerate metrics."""
    assert isinstance(objective, Objective), "objective lacks name, direction or score(metrics)"
    assert isinstance(objective.name, str) and objective.name, "objective.name must be a non-empty string"
    assert objective.direction in ("max", "min"), f"direction {objective.direction!r} must be 'max' or 'min'"
    for m in sample_metrics():
        s = objective.score(m)
        assert s is None or (isinstance(s, float) and math.isfinite(s)), f"score({m}) = {s!r}: not a finite float"



def check_catalog(name: str) -> None:
    """The registered catalogue loads, has unique names and positive motor data, and its motors' no-load speeds
    agree with their own electrical model (within 10 %)."""

    cat = load_catalog(name)
    names = cat.names()
    assert names and len(names) == len(set(names)), "catalogue names must be unique and non-empty"
    for a in cat:
        for f in ("stall_torque", "mass", "kt", "resistance", "gear_ratio", "voltage"):
            v = float(getattr(a, f))
            assert math.isfinite(v) and v > 0, f"{a.name}: {f} = {v} must be positive and finite"
    assert all(r["ok"] for r in no_load_check(cat)), "a motor's no-load speed contradicts its electrical model"



def _square(x: int) -> int:
    return x * x



def check_executor(factory: ExecutorFactory, workers: int = 2) -> None:
    """``map`` returns every result in item order (with a picklable module-level function)."""
    ex = factory(workers)
    assert hasattr(ex, "map"), "executor lacks map(fn, items)"
    assert list(ex.map(_square, [3, 1, 2])) == [9, 1, 4], "map must return fn(item) in item order"
    assert list(ex.map(_square, [])) == [], "map over no items must return []"


def check_robot_family(family: Any) -> None:
    """Contract check for a robot family: design variables named with units, a non-empty box whose centre region
    holds an admissible design, and a robot built there that both writers describe and MuJoCo loads standing.
    Raises ``AssertionError`` naming the violated clause."""


    configure = getattr(family, CONFIGURE_HOOK, None)
    if configure is not None:  # a family that takes settings is checked as configured by its own example
        example = getattr(family, "contract_example", None)
        assert example is not None, "a family with configure() must give a contract_example [robot] table"
        family = configure(example, "<contract>")
    assert isinstance(family, RobotFamily), "object does not implement the RobotFamily protocol"
    names = [v.name for v in family.design_variables]
    assert len(names) == 2 and len(set(names)) == 2, f"two distinct design variables expected, got {names}"
    assert all(v.unit and v.description for v in family.design_variables), "every design variable needs a unit and a description"
    assert family.joint_types and len(set(family.joint_types)) == len(family.joint_types), "joint types must be distinct"
    assert tuple(family.layout.joint_types) == tuple(family.joint_types), "joint_types must be the layout's"
    body = Body()
    catalog = load_catalog("default")
    bounds = family.link_bounds(body, catalog, 0.0)
    (ulo, uhi), (llo, lhi) = bounds.upper, bounds.lower
    assert 0 < ulo <= uhi and 0 < llo <= lhi, f"link bounds must be positive intervals, got {bounds}"
    grid_u, grid_l = np.meshgrid(np.linspace(ulo, uhi, 7), np.linspace(llo, lhi, 7))
    mask = np.asarray(family.admissible(grid_u, grid_l))
    assert mask.shape == grid_u.shape and mask.dtype == bool, "admissible must return a boolean array of the input shape"
    assert mask.any(), "no admissible design on a 7 × 7 grid of the box"
    i, j = np.argwhere(mask)[len(np.argwhere(mask)) // 2]
    assert family.rules.explain(float(grid_u[i, j]), float(grid_l[i, j])) == "", "rules.explain must be '' when admissible"
    morph = Morphology(float(grid_u[i, j]), float(grid_l[i, j]))
    pose = family.stance(morph)
    acts = nominal_actuators(family.joint_types, "default")
    gains = family.tune_pd(morph, 0.0, body, {jt: float(acts[jt].mass) for jt in family.joint_types})
    assert all(gains.kp[jt] > 0 and gains.kd[jt] > 0 for jt in family.joint_types), "PD gains must be positive"
    desc = family.build(morph, body, acts, 0.0, gains, pose.as_tuple())
    assert desc.total_mass > 0, "a built robot must have a positive mass"
    model = mujoco.MjModel.from_xml_string(desc.to_mjcf(standalone=True))
    joints = desc.joint_names()
    assert list(joints) == list(family.layout.joint_names), "the robot's joints must be the layout's, in its order"
    assert model.nu == len(joints), f"one actuator per joint expected ({model.nu} for {len(joints)} joints)"
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "stance") >= 0, "the MJCF needs a 'stance' keyframe"
    assert "<robot" in desc.to_urdf(), "to_urdf must write a URDF robot"


def check_controller(ctrl: Controller, steps: int = 5, seed: int = 0, layout: JointLayout | None = None) -> None:
    """Contract check for a controller instance: shapes, dtypes, bounds, determinism of ``reset`` and finiteness.

    Resets, steps ``steps`` random in-bound actions and one extreme action, resets a subset with a mask. Joint
    targets must be ``(n_envs, layout.n_joints)`` and leg phases ``(n_envs, layout.n_legs)``.
    Raises ``AssertionError`` naming the violated clause.
    """
    layout = default_layout() if layout is None else layout
    n, nj, nl = ctrl.n_envs, layout.n_joints, layout.n_legs
    assert isinstance(ctrl, Controller), "object does not implement the Controller protocol"
    low, high = np.asarray(ctrl.action_low), np.asarray(ctrl.action_high)
    assert low.shape == high.shape == (ctrl.action_dim,), f"action bounds must have shape ({ctrl.action_dim},)"
    assert np.all(low < high), "action_low must be < action_high"
    rng = np.random.default_rng(seed)
    ctrl.reset(None, None)
    obs0 = ctrl.observation()
    assert obs0.shape == (n, ctrl.obs_dim) and obs0.dtype == np.float32, f"observation shape/dtype {obs0.shape}"
    for _ in range(steps):
        a = rng.uniform(low, high, size=(n, ctrl.action_dim))
        q = ctrl.step(a)
        assert q.shape == (n, nj), f"step must return (n, {nj}) joint targets, got {q.shape}"
        assert np.all(np.isfinite(q)), "joint targets must be finite"
    q = ctrl.step(np.tile(high, (n, 1)) * 10.0)
    assert np.all(np.isfinite(q)) and np.all(np.isfinite(ctrl.observation())), "extreme action broke the state"
    for key, val in ctrl.params().items():
        assert np.asarray(val).shape[0] == n, f"params()[{key!r}] must have leading dimension n_envs"
    phases = np.asarray(ctrl.leg_phases())
    assert phases.shape == (n, nl) and np.all(np.isfinite(phases)), \
        f"leg_phases() must be finite (n, {nl}), got {phases.shape}"
    mask = np.zeros(n, dtype=bool)
    mask[0] = True
    ctrl.reset(mask, None)
    assert np.allclose(ctrl.observation()[0], obs0[0]), "reset(mask) must restore the initial state of masked envs"
    ctrl.reset(None, None)
    assert np.allclose(ctrl.observation(), obs0), "reset(None, None) must be deterministic"
