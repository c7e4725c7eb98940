"""Design search: motor sets priced on a gait, the screen, the Pareto front, and a smoke synthesis with a screen."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from glamdring_core.actuators import load_catalog
from glamdring_core.base.pareto import pareto_mask
from glamdring_core.evaluation.rollouts import VariantMetrics
from glamdring_core.judge.feasibility import payload_margin
from glamdring_core.judge.motor_sets import Limits, best_motor_set, non_dominated, price_motor_sets
from glamdring_core.pipeline.screen import screen_points
from glamdring_robot_quadruped.constants import JOINT_TYPES
from glamdring_robot_quadruped.morphology import DEFAULT_RULES, LinkBounds, admissible_mask
from tests.helpers import SCREEN_SPEC


def _metrics(run: Path) -> tuple[VariantMetrics, dict]:
    """The first trained variant's evaluation and the motors it was built with."""
    m = VariantMetrics.from_dict(json.loads((run / "evaluations.json").read_text())[0])
    built = json.loads((run / "variants.json").read_text())[0]["actuators"]
    return m, built


def test_the_built_set_prices_to_its_own_simulation(screened_run):
    m, built = _metrics(screened_run)
    catalog = load_catalog("default")
    acts = {j: catalog.get(built[j]) for j in JOINT_TYPES}
    sets = price_motor_sets(m, acts, catalog, Limits(0.0, 5.0, 2000.0, 0.15), feasible_only=False)
    assert len(sets) == len(catalog) ** 3
    own = next(s for s in sets if s.actuators == built)
    assert not own.estimated
    assert own.cot == pytest.approx(m.cot, rel=1e-9)
    assert own.max_actuator_power == pytest.approx(m.max_actuator_power, rel=1e-9)
    assert own.total_mass == pytest.approx(m.total_mass)
    assert own.payload_margin == pytest.approx(payload_margin(m, acts, 0.15), rel=1e-9)
    assert all(s.estimated for s in sets if s.actuators != built)


def test_heavier_motors_scale_torque_and_mass(screened_run):
    m, built = _metrics(screened_run)
    catalog = load_catalog("default")
    acts = {j: catalog.get(built[j]) for j in JOINT_TYPES}
    light = min(catalog, key=lambda a: a.mass)
    sets = price_motor_sets(m, acts, catalog, Limits(0.0, 5.0, 2000.0, 0.15), feasible_only=False)
    all_light = next(s for s in sets if set(s.actuators.values()) == {light.name})
    delta = 4 * sum(light.mass - acts[j].mass for j in JOINT_TYPES)
    assert all_light.total_mass == pytest.approx(m.total_mass + delta)
    # the lightest unit is the weakest: the gait's torques exceed it, so the set is refused with a reason
    assert not all_light.feasible and any("does not cover" in r for r in all_light.reasons)


def test_speed_objective_reduces_to_the_cheapest_covering_set(screened_run):
    m, built = _metrics(screened_run)
    catalog = load_catalog("default")
    acts = {j: catalog.get(built[j]) for j in JOINT_TYPES}
    sets = price_motor_sets(m, acts, catalog, Limits(0.0, 5.0, 2000.0, 0.15))
    pick = best_motor_set("speed", sets)
    assert pick is not None
    assert pick[0].cost_usd == min(s.cost_usd for s in sets)
    cot = best_motor_set("cot", sets)
    assert cot is not None and cot[0].cot == min(s.cot for s in sets if s.cot is not None)


def test_max_cost_bounds_the_choice(screened_run):
    m, built = _metrics(screened_run)
    catalog = load_catalog("default")
    acts = {j: catalog.get(built[j]) for j in JOINT_TYPES}
    sets = price_motor_sets(m, acts, catalog, Limits(0.0, 5.0, 2000.0, 0.15))
    cap = float(np.median([s.cost_usd for s in sets]))
    capped = price_motor_sets(m, acts, catalog, Limits(0.0, 5.0, 2000.0, 0.15, max_cost_usd=cap))
    assert capped and all(s.cost_usd <= cap for s in capped) and len(capped) < len(sets)


def test_pareto_mask():
    v = np.array([[1.0, 1.0], [2.0, 0.5], [2.0, 2.0], [1.0, 1.0], [np.nan, 0.0]])
    assert pareto_mask(v).tolist() == [True, True, False, True, True]


def test_non_dominated_keeps_the_front(screened_run):
    m, built = _metrics(screened_run)
    catalog = load_catalog("default")
    acts = {j: catalog.get(built[j]) for j in JOINT_TYPES}
    sets = price_motor_sets(m, acts, catalog, Limits(0.0, 5.0, 2000.0, 0.15))
    front = non_dominated(sets)
    assert front and len(front) <= len(sets)
    for f in front:
        assert not any(s.cot < f.cot and s.cost_usd < f.cost_usd and s.payload_margin > f.payload_margin for s in sets)


def test_screen_points_are_admissible_seeded_and_spread():
    bounds = LinkBounds((0.12, 0.54), (0.12, 0.54))
    a = screen_points(bounds, 64, 0, DEFAULT_RULES)
    assert len(a) == 64
    assert a == screen_points(bounds, 64, 0, DEFAULT_RULES)
    assert a != screen_points(bounds, 64, 1, DEFAULT_RULES)
    u = np.array([p.l_upper for p in a])
    low = np.array([p.l_lower for p in a])
    assert admissible_mask(u, low, DEFAULT_RULES).all()
    assert u.min() < 0.2 and u.max() > 0.45  # spread over the box, not clustered


def test_screened_synthesis_writes_front_pareto_and_finalists(screened_run):
    result = json.loads((screened_run / "result.json").read_text())
    assert result["status"] == "feasible"
    assert result["screen"]["n"] == 12 and result["screen"]["rebuilt"] >= 4
    assert result["screen"]["wall_seconds"] > 0
    front = json.loads((screened_run / "front.json").read_text())
    keys = {"upper", "lower", "actuators", "velocity", "cot", "cot_mechanical", "max_actuator_power",
            "payload_margin", "cost_usd", "feasible"}
    assert front and all(keys <= set(e) for e in front) and all(e["feasible"] for e in front)
    assert any(e["pareto"] for e in front)
    assert (screened_run / "pareto.png").stat().st_size > 10_000
    assert "pareto.png" in (screened_run / "report.md").read_text()
    assert "Why this design" in (screened_run / "report.md").read_text()
    finalists = result["finalists"]
    assert 1 <= len(finalists) <= 2
    chosen = next(f for f in finalists if f["variant"] == result["design"]["variant"])
    assert chosen["actuators"] == result["design"]["actuators"]
    assert chosen["cot"] == pytest.approx(result["metrics"]["cot"])
    assert result["design"]["policy_source"] in ("group", "refined", "init")
    # the bodies are ranked on the median of their replicas' CoT, and the best replica is the one shipped
    feasible = [f for f in finalists if f["feasible"]]
    assert chosen["replica_spread"]["cot_median"] == min(f["replica_spread"]["cot_median"] for f in feasible)
    assert chosen["cot"] == chosen["replica_spread"]["cot_min"]
    # every trained variant is built with its chosen motors
    for v in json.loads((screened_run / "variants.json").read_text()):
        assert set(v["actuators"]) == set(JOINT_TYPES)


def test_each_finalist_reports_its_replicas_trained_apart(screened_run):
    """K = 4 with the default two replicas: two bodies, each trained in two groups that no replica shares."""
    result = json.loads((screened_run / "result.json").read_text())
    variants = json.loads((screened_run / "variants.json").read_text())
    assert len({(v["l_upper"], v["l_lower"]) for v in variants}) == 2
    for f in result["finalists"]:
        reps = f["replicas"]
        assert len(reps) == 2 and f["variant"] in [r["variant"] for r in reps]
        assert all(r["cot"] is not None for r in reps)
        mates = [variants[r["variant"]] for r in reps]
        assert len({v["group"] for v in mates}) == 2  # each replica its own training
        assert len({(v["l_upper"], v["l_lower"], tuple(sorted(v["actuators"].items()))) for v in mates}) == 1
        sp = f["replica_spread"]
        assert sp["n"] == 2 and sp["cot_min"] <= sp["cot_median"] <= sp["cot_max"]
    assert "median" in result["choice"]
    assert "replicas' CoT" in (screened_run / "report.md").read_text()


def test_bodies_rank_on_their_replicas_median_with_failures_last():
    from glamdring_core.pipeline.replicas import BodyReplicas, rank_bodies, replica_count

    lucky = BodyReplicas(0, {0: 0.70, 4: 1.10})  # best single training, worse median
    steady = BodyReplicas(1, {1: 0.80, 5: 0.82})
    failing = BodyReplicas(2, {2: 0.60, 6: None})
    assert [b.body for b in rank_bodies([lucky, steady, failing], 1.0)] == [1, 0, 2]
    assert lucky.best(1.0) == 0 and failing.best(1.0) == 2 and failing.median() == 0.60
    assert BodyReplicas(3, {3: None}).best(1.0) is None
    assert [b.body for b in rank_bodies([lucky, steady], -1.0)] == [0, 1]  # a score to maximise
    assert replica_count(2, 8) == 2 and replica_count(3, 2) == 2 and replica_count(1, 8) == 1


def test_each_candidate_keeps_its_own_best_checkpoint(screened_run):
    """``[search] checkpoint = "variant"`` (the default): every trained candidate has its own policy directory."""
    from glamdring_core.training.group_training import load_policy, variant_dir

    evaluations = json.loads((screened_run / "evaluations.json").read_text())
    for v in json.loads((screened_run / "variants.json").read_text()):
        d = variant_dir(screened_run / "groups" / f"g{v['group']:02d}", v["index"])
        _, meta = load_policy(d)
        score = meta["selection"]["score"]
        assert score[:2] in ([0, 0], [0, 1], [1, 1])
        assert meta["action_mode"] and meta["observation_bounds"] is not None
        # selection scored the variant on its own, exactly as its evaluation (the smoke budget selects once)
        assert meta["selection"]["velocity"] == evaluations[v["index"]]["velocity"]
        if score[0] == 1:
            assert score[2] == -evaluations[v["index"]]["cot"]


def test_variant_bests_are_kept_per_variant_not_per_group(monkeypatch, tmp_path):
    """A checkpoint that is worse for the group but better for one variant becomes that variant's best only."""
    import glamdring_core.training.callbacks as tr
    import glamdring_core.training.group_job as gj
    from glamdring_core.env.reward import Band, RewardConfig
    from glamdring_core.spec.presets import PRESETS
    from glamdring_core.training.log import TrainingLog

    def metrics(velocity: float, cot: float) -> VariantMetrics:
        points = {j: [[1.0, 1.0], [-2.0, 3.0]] for j in JOINT_TYPES}
        return VariantMetrics(velocity=velocity, upright=True, upright_fraction=1.0, first_fall_time=None,
                              actuator_power=(10.0,) * 12, max_actuator_power=10.0, total_power=120.0, cot=cot,
                              total_mass=20.0, operating_points=points, cpg={}, phases=[], seconds=10.0)

    # two checkpoints: the first is better for variant 10, the second for variant 11 and for the group's mean
    rounds = iter([[metrics(0.5, 1.0), metrics(0.5, 3.0)], [metrics(0.5, 1.4), metrics(0.5, 1.2)]])
    monkeypatch.setattr(tr, "evaluate_each", lambda job, policy: next(rounds))
    saved: list[tuple[str, dict]] = []
    monkeypatch.setattr(tr, "save_policy", lambda model, d, *a, extra=None, **k: saved.append((Path(d).name, extra)))

    class Model:
        num_timesteps = 100
        policy = None

    job = gj.GroupJob(group=0, robots=(None, None), band=Band(0.0, 5.0, 2000.0), cfg=PRESETS["smoke"],
                      reward=RewardConfig(), out_dir=str(tmp_path), seed=0, objective="cot", variant_ids=(10, 11))
    sel = tr.Selector(job, TrainingLog(2))
    sel.evaluate(Model(), 1)
    sel.evaluate(Model(), 2)
    names = [n for n, _ in saved]
    assert names.count("variant_10") == 1 and names.count("variant_11") == 2
    assert [e["selection"]["update"] for n, e in saved if n == "variant_10"] == [1]


def test_screened_synthesis_resumes_to_the_same_result(cli, screened_run, tmp_path):
    import shutil

    from tests.helpers import stable_result

    run = Path(shutil.copytree(screened_run, tmp_path / "run"))  # a private copy: the resume rewrites its files
    before = stable_result(json.loads((run / "result.json").read_text()))
    spec = screened_run.parent / "screen.toml"
    res = cli(["run", str(spec), "--out", str(run), "--workers", "1", "--quiet"])
    assert res.exit_code == 0, res.output
    after = stable_result(json.loads((run / "result.json").read_text()))
    after["screen"]["wall_seconds"] = before["screen"]["wall_seconds"]
    assert after == before


def test_screen_below_k_is_refused(cli, tmp_path):
    spec = tmp_path / "bad.toml"
    spec.write_text(SCREEN_SPEC.replace("screen = 12", "screen = 2"))
    res = cli(["validate", str(spec)])
    assert res.exit_code == 2
    assert "search.screen" in res.output and "K = 4" in res.output


def test_paper_pipeline_is_one_setting_away(cli, tmp_path):
    """screen = 0 and assignment = "cheapest": no screen, K Latin-hypercube bodies on the nominal motor, the
    cheapest covering motors (the paper's pipeline)."""
    from glamdring_core.actuators import assign
    from glamdring_core.judge.feasibility import joint_points, rms_by_joint_type

    spec = tmp_path / "paper.toml"
    spec.write_text(SCREEN_SPEC.replace("screen = 12", "screen = 0\nassignment = \"cheapest\""))
    out = tmp_path / "run"
    res = cli(["run", str(spec), "--out", str(out), "--workers", "1", "--quiet"])
    assert res.exit_code == 0, res.output
    assert not (out / "screen.json").exists() and not (out / "front.json").exists()
    result = json.loads((out / "result.json").read_text())
    assert result["screen"] is None and result["finalists"] is None
    assert not list((out / "groups").glob("*/variant_*")), "the paper's pipeline judges with the group's checkpoint"
    variants = json.loads((out / "variants.json").read_text())
    assert all("actuators" not in v for v in variants)
    catalog = load_catalog("default")
    for row in result["variants"]:
        m = VariantMetrics.from_dict({**json.loads((out / "evaluations.json").read_text())[row["index"]]})
        expected = assign({j: joint_points(m, j) for j in JOINT_TYPES}, catalog, 0.15,
                          rms_by_joint_type(m)).actuators
        assert row["actuators"] == expected


def test_the_cot_design_search_pays_for_efficiency(tmp_path):
    """``[search] reward = "objective"``: a CoT design search trains with ``w_power_cot``; ``"paper"``, another
    objective or the paper's pipeline (``screen = 0``) with the default ``w_power``."""
    from types import SimpleNamespace

    from glamdring_core.env.reward import RewardConfig
    from glamdring_core.pipeline.context import training_reward
    from glamdring_core.spec.loader import load_spec

    def weight(extra: str, objective: str = "cot") -> float:
        spec = tmp_path / f"s{abs(hash((extra, objective)))}.toml"
        spec.write_text(SCREEN_SPEC.replace('objective = "cot"', f'objective = "{objective}"')
                        .replace("finalists = 2", f"finalists = 2\n{extra}"))
        return training_reward(SimpleNamespace(spec=load_spec(spec))).w_power

    default = RewardConfig()
    assert default.w_power_cot > default.w_power
    assert weight("") == default.w_power_cot
    assert weight('reward = "paper"') == default.w_power
    assert weight("", objective="speed") == default.w_power
    paper = tmp_path / "paper.toml"
    paper.write_text(SCREEN_SPEC.replace("screen = 12", "screen = 0"))
    assert training_reward(SimpleNamespace(spec=load_spec(paper))).w_power == default.w_power


@pytest.mark.parametrize("passes_as_built", [True, False])
def test_the_revisit_takes_a_new_set_only_if_the_gait_passes_with_it(monkeypatch, screened_run, tmp_path,
                                                                      passes_as_built):
    """The re-pricing on the trained gait is an estimate: another set it picks is taken when the rebuilt candidate
    still passes, and refused (the built set kept) when the candidate fails with it but passed with the old one."""
    from types import SimpleNamespace

    import attrs

    import glamdring_core.pipeline.design_search as ds
    from glamdring_core.pipeline.context import Context, Variant
    from glamdring_core.spec.loader import load_spec

    m, built = _metrics(screened_run)
    variant = Variant.from_dict(json.loads((screened_run / "variants.json").read_text())[0])
    strongest = max(load_catalog("default").actuators, key=lambda a: a.stall_torque).name
    other = {j: strongest for j in JOINT_TYPES}  # another set that covers this gait: the catalogue's strongest
    if other == built:
        other = {**built, "hip_roll": next(a.name for a in load_catalog("default").actuators if a.name != strongest)}
    stalled = attrs.evolve(m, velocity=-0.05, upright=False, upright_fraction=0.3, first_fall_time=1.0, cot=None)
    monkeypatch.setattr(ds, "price", lambda ctx, i, lu, ll, metrics, motors: SimpleNamespace(
        best=None if motors == other else SimpleNamespace(actuators=other)))
    monkeypatch.setattr(ds, "zero_shot", lambda ctx, i, v, acts, bounds: (None, m if passes_as_built else stalled))
    spec = load_spec(screened_run / "spec.resolved.toml")
    ctx = Context.create(spec, tmp_path / "ctx")
    bounds = LinkBounds(tuple(json.loads((screened_run / "bounds.json").read_text())["upper"]),
                        tuple(json.loads((screened_run / "bounds.json").read_text())["lower"]))
    said: list[str] = []
    (got,) = ds.revisit(ctx, [variant], [m], bounds, said.append)
    if passes_as_built:
        assert got.actuators == other and got.rounds == 1
    else:
        assert got.actuators == built and got.feasible and "keeping" in said[-1]
