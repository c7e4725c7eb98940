"""LinkBounds (Algorithm 1 line 2), admissibility rules and the stance pose."""

from __future__ import annotations

import itertools
import json
import re
from pathlib import Path

import attrs
import numpy as np
import pytest

from glamdring_core.base.errors import FieldError
from glamdring_robot_quadruped.constants import FOOT_RADIUS, HIP_GIMBAL_RADIUS, KNEE_LIMITS, leg_link_mass
from glamdring_robot_quadruped.kinematics import foot_position_sagittal, hip_to_foot_distance
from glamdring_robot_quadruped.morphology import (
    AdmissibilityRules,
    Body,
    BoundsConstants,
    EmptyDesignSpaceError,
    LinkBounds,
    Morphology,
    admissible_mask,
    compute_link_bounds,
    is_admissible,
    required_hip_torque,
    stance_pose,
)

DOCS = Path(__file__).resolve().parents[1] / "docs" / "morphology.md"


@attrs.frozen
class FakeActuator:
    name: str
    stall_torque: float
    mass: float


@attrs.frozen
class FakeCatalog:
    actuators: tuple

    def strongest(self):
        return max(self.actuators, key=lambda a: a.stall_torque)


RS04 = FakeActuator("RobStride 04", 120.0, 1.42)
GO = FakeActuator("GO-M8010-6", 23.7, 0.53)
DEFAULT = FakeCatalog((GO, RS04))
WEAK = FakeCatalog((GO,))


def test_paper_box_with_paper_body():
    b = compute_link_bounds(Body(), DEFAULT, 0.0)
    for lo, hi in (b.upper, b.lower):
        assert lo == pytest.approx(0.118, abs=0.005)
        assert hi == pytest.approx(0.540, abs=0.005)


def test_paper_box_with_real_default_catalogue():
    actuators = pytest.importorskip("glamdring_core.actuators")
    cat = actuators.load_catalog("default")
    assert cat.strongest().stall_torque == pytest.approx(120.0)
    b = compute_link_bounds(Body(), cat, 0.0)
    assert b.upper == b.lower
    assert b.upper[0] == pytest.approx(0.118, abs=0.005) and b.upper[1] == pytest.approx(0.540, abs=0.005)


def test_heavier_payload_and_weaker_catalogue_shrink_the_upper_bound():
    base = compute_link_bounds(Body(), DEFAULT, 0.0).upper[1]
    heavy = compute_link_bounds(Body(), DEFAULT, 60.0).upper[1]
    weak = compute_link_bounds(Body(), WEAK, 0.0).upper[1]
    assert heavy < base - 0.1 and weak < base - 0.1
    # the torque condition binds exactly at the new corner: required torque = stall torque
    assert required_hip_torque(heavy, heavy, Body(), 60.0, RS04.mass) == pytest.approx(RS04.stall_torque, rel=1e-6)
    assert required_hip_torque(weak, weak, Body(), 0.0, GO.mass) == pytest.approx(GO.stall_torque, rel=1e-6)
    # monotone in payload
    ups = [compute_link_bounds(Body(), DEFAULT, p).upper[1] for p in (0, 10, 20, 40, 60)]
    assert all(a >= b for a, b in itertools.pairwise(ups))


def test_longer_body_raises_the_cap_and_lower_bound_is_catalogue_independent():
    short = compute_link_bounds(Body(length=0.6), DEFAULT, 0.0)
    paper = compute_link_bounds(Body(), DEFAULT, 0.0)
    longer = compute_link_bounds(Body(length=0.9), DEFAULT, 0.0)
    assert short.upper[1] == pytest.approx(0.45) and paper.upper[1] == pytest.approx(0.54)
    assert longer.upper[1] > paper.upper[1]
    assert short.upper[0] == paper.upper[0] == compute_link_bounds(Body(), WEAK, 0.0).upper[0]


def test_empty_design_space_is_a_clean_error():
    tiny = FakeCatalog((FakeActuator("MX-64", 6.0, 0.135),))
    with pytest.raises(EmptyDesignSpaceError, match="MX-64"):
        compute_link_bounds(Body(), tiny, 60.0)


def test_lower_bound_clears_the_gimbal_over_the_whole_box():
    c = BoundsConstants()
    b = compute_link_bounds(Body(), DEFAULT, 0.0)
    rng = np.random.default_rng(0)
    pts = b.lo + rng.random((2000, 2)) * (b.hi - b.lo)
    pts = np.vstack([pts, b.lo])  # include the decisive corner
    need = c.hip_gimbal_radius + c.foot_radius + c.clearance_margin
    d = np.array([hip_to_foot_distance(u, low, c.knee_flexion_limit) for u, low in pts])
    assert d.min() >= need - 1e-12
    assert d.min() == pytest.approx(need, abs=1e-9)  # and the bound is tight at (lo, lo)
    # a shorter leg would hit it
    lo = b.upper[0] * 0.95
    assert hip_to_foot_distance(lo, lo, c.knee_flexion_limit) < need


def test_constants_are_shared_and_sane():
    assert leg_link_mass(0.5) == pytest.approx(0.5)
    assert KNEE_LIMITS[0] == pytest.approx(-2.7227)
    assert 0 < FOOT_RADIUS < HIP_GIMBAL_RADIUS + FOOT_RADIUS < 0.1


def test_link_bounds_json_shape():
    d = compute_link_bounds(Body(), DEFAULT, 0.0).to_dict()
    assert set(d) == {"upper", "lower"} and all(len(v) == 2 for v in d.values())
    json.dumps(d)
    with pytest.raises(FieldError, match=r"upper = \(0.3, 0.2\).*0 < lo ≤ hi"):
        LinkBounds(upper=(0.3, 0.2), lower=(0.1, 0.2))


def test_stance_pose_puts_the_foot_under_the_hip():
    m = Morphology(0.213, 0.213)
    pose = stance_pose(m)
    assert pose.hip_roll == 0.0 and pose.height == pytest.approx(0.75 * 0.426)
    x, z = foot_position_sagittal(m.l_upper, m.l_lower, pose.hip_pitch, pose.knee)
    assert float(x) == pytest.approx(0.0, abs=1e-12) and float(z) == pytest.approx(-pose.height)
    assert KNEE_LIMITS[0] <= pose.knee <= KNEE_LIMITS[1] and pose.knee < -1.0
    hr, hp, k, h = pose  # unpacks as the robot model expects
    assert (hr, hp, k, h) == (pose.hip_roll, pose.hip_pitch, pose.knee, pose.height)


def test_admissibility_rules():
    assert is_admissible(Morphology(0.3, 0.3)) == (True, "")
    ok, why = is_admissible(Morphology(0.2, 0.3))
    assert not ok and "aspect ratio 1.500" in why
    assert is_admissible(Morphology(0.2, 0.2 * 1.27))[0]
    # a stance height the joint limits cannot reach: nearly straight legs need knee > −0.1 rad
    ok, why = is_admissible(Morphology(0.3, 0.3), AdmissibilityRules(stance_height_fraction=0.9999))
    assert not ok and "knee" in why
    # vectorised mask agrees with the scalar rule
    rng = np.random.default_rng(1)
    lu, ll = 0.1 + 0.5 * rng.random(500), 0.1 + 0.5 * rng.random(500)
    mask = admissible_mask(lu, ll)
    assert mask.tolist() == [is_admissible(Morphology(a, b))[0] for a, b in zip(lu, ll, strict=True)]


def test_bad_morphology_is_a_field_error():
    from glamdring_core.base.errors import FieldError

    with pytest.raises(FieldError, match="l_upper"):
        Morphology(-0.1, 0.2)
    with pytest.raises(FieldError, match="body.mass"):
        Body(mass=0.0)


def test_every_constant_is_documented():
    text = DOCS.read_text()
    names = [f.name for f in attrs.fields(BoundsConstants)] + [f.name for f in attrs.fields(AdmissibilityRules)]
    names += ["LINK_LINEAR_DENSITY", "FOOT_RADIUS", "FOOT_MASS", "HIP_GIMBAL_RADIUS", "HIP_ROLL_LIMITS",
              "HIP_PITCH_LIMITS", "KNEE_LIMITS", "MAX_REDRAWS", "PROBE", "omega_n", "zeta", "supported_fraction"]
    missing = [n for n in names if not re.search(rf"`{n}`", text)]
    assert not missing, missing


def test_bounds_cli_json():
    pytest.importorskip("glamdring_core.spec.loader")
    pytest.importorskip("glamdring_core.actuators")
    from click.testing import CliRunner

    from glamdring_core.cli.design import bounds
    from glamdring_core.spec.loader import bundled_spec

    r = CliRunner().invoke(bounds, [str(bundled_spec("default")), "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["upper"][0] == pytest.approx(0.118, abs=0.005) and d["upper"][1] == pytest.approx(0.54, abs=0.005)
    assert d["lower"] == d["upper"]
    bad = CliRunner().invoke(bounds, ["/no/such/spec.toml", "--json"])
    assert bad.exit_code == 2 and "Traceback" not in bad.output
