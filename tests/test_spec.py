"""Spec validation: every bad spec gives one SpecError naming the exact field; valid specs round-trip."""

from __future__ import annotations

import re
import string
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from glamdring_core.base.errors import SpecError
from glamdring_core.spec.loader import Spec, bundled_spec, load_spec, override, spec_from_dict
from glamdring_core.spec.resolved import spec_to_toml_dict


def write(tmp_path, text: str):
    p = tmp_path / "spec.toml"
    p.write_text(text)
    return p


BAD_SPECS = [
    ("[task]\nv_min = 3.0\nv_max = 1.0\n", "task.v_min", "v_min > v_max"),
    ("[task]\nv_min = -0.1\n", "task.v_min", "[0, 20]"),
    ("[task]\nv_max = 0\n", "task.v_max", "(0, 20]"),
    ("[task]\nv_min = \"fast\"\n", "task.v_min", "expected a number"),
    ("[task]\np_max = -5.0\n", "task.p_max", "(0, 10000]"),
    ("[task]\np_max = true\n", "task.p_max", "expected a number"),
    ("[task]\nobjective = \"fastest\"\n", "task.objective", "cot, payload, speed"),
    ("[task]\npayload = -1.0\n", "task.payload", "[0, 200]"),
    ("[search]\nreselect = \"yes\"\n", "search.reselect", "expected true or false"),
    ("[search]\nreselect = 1\n", "search.reselect", "expected true or false"),
    ("[task]\npayload = 5.0\npayload_fraction = 0.5\n", "task.payload_fraction", "not both"),
    ("[task]\nvmin = 0.3\n", "task.vmin", "did you mean 'v_min'"),
    ("[taks]\nv_min = 0.3\n", "taks", "did you mean 'task'"),
    ("[catalog]\nmargin = 1.5\n", "catalog.margin", "[0, 1)"),
    ("[search]\nK = 30\ngroup_size = 4\n", "search.K", "multiple of search.group_size"),
    ("[search]\nk = 32\n", "search.k", "did you mean 'K'"),
    ("[search]\nK = 0\n", "search.K", "[1, 1024]"),
    ("[search]\nK = 8.5\n", "search.K", "expected an integer"),
    ("[search]\nK = 4\ngroup_size = 8\n", "search.group_size", "≤ K"),
    ("[search]\nseed = -3\n", "search.seed", "[0, 2^32)"),
    ("[body]\nlength = 0.0\n", "body.length", "[0.1, 3]"),
    ("[body]\nwidth = 1.0\nlength = 0.72\n", "body.width", "≤ body.length"),
    ("[body]\nmass = \"seven\"\n", "body.mass", "expected a number"),
    ("[training]\npreset = \"huge\"\n", "training.preset", "smoke, quick, standard, paper"),
    ("[training.overrides]\ntotal_timestep = 1000\n", "training.overrides.total_timestep", "did you mean 'total_timesteps'"),
    ("[training.overrides]\nn_envs = 0\n", "training.overrides.n_envs", "an integer in [1, 256]"),
    ("[training.overrides]\ngamma = 1.5\n", "training.overrides.gamma", "(0, 1]"),
    ("[training.overrides]\nnormalize_reward = 1\n", "training.overrides.normalize_reward", "true or false"),
    ("[training.overrides]\nbatch_size = 100000\n", "training.overrides.batch_size", "n_envs·n_steps"),
    ("task = 3\n", "task", "expected a table"),
    ("[task\nv_min = 1\n", "<toml>", "TOML syntax error"),
]


@pytest.mark.parametrize("text,field,allowed", BAD_SPECS, ids=[b[1] + ":" + b[2][:12] for b in BAD_SPECS])
def test_bad_spec_names_field(tmp_path, text, field, allowed):
    path = write(tmp_path, text)
    with pytest.raises(SpecError) as info:
        load_spec(path)
    err = info.value
    assert err.field == field
    msg = str(err)
    assert str(path) in msg and field in msg and allowed in msg


def test_missing_file_is_clean_error(tmp_path):
    with pytest.raises(SpecError) as info:
        load_spec(tmp_path / "nope.toml")
    assert "file not found" in str(info.value)


def test_bundled_specs_load():
    default = load_spec(bundled_spec("default"))
    assert default.task.v_min == 0.3 and default.catalog.margin == 0.15 and default.search.group_size == 4
    assert (default.body.length, default.body.width, default.body.height, default.body.mass) == (0.72, 0.18, 0.22, 7.0)
    assert load_spec(bundled_spec("payload50")).task.payload_mass == pytest.approx(9.83)
    assert load_spec(bundled_spec("power40w")).task.p_max == 40.0


def test_payload_fraction_resolves_against_nominal_mass(tmp_path):
    spec = load_spec(write(tmp_path, "[task]\npayload_fraction = 0.25\n"))
    assert spec.task.payload_mass == pytest.approx(0.25 * 19.67)


def test_k_defaults_to_preset_and_paper_value():
    assert spec_from_dict({"training": {"preset": "standard"}}).k == 32
    assert spec_from_dict({"training": {"preset": "paper"}}).k == 32
    assert spec_from_dict({"search": {"K": 16}}).k == 16


def test_cli_overrides_beat_spec_and_are_validated():
    spec = load_spec(bundled_spec("default"))
    s2 = override(spec, objective="speed", preset="smoke", seed=7)
    assert (s2.task.objective, s2.training.preset, s2.search.seed) == ("speed", "smoke", 7)
    with pytest.raises(SpecError) as info:
        override(spec, k=6)
    assert info.value.field == "search.K"


def test_round_trip():
    spec = load_spec(bundled_spec("default"))
    again = spec_from_dict(spec_to_toml_dict(spec), spec.source)
    assert again == spec


def test_robust_and_terrain_fields_survive_the_resolved_spec():
    for name in ("robust", "rough"):
        spec = load_spec(bundled_spec(name))
        again = spec_from_dict(spec_to_toml_dict(spec), spec.source)
        assert again == spec
    robust = load_spec(bundled_spec("robust"))
    assert robust.task.robustness == 0.9 and robust.training_config.randomize
    assert load_spec(bundled_spec("rough")).task.ground is not None


# -------------------------------------------------------------------------------------------------------------------
# fuzz: random TOML-like documents give a Spec or a clean SpecError, nothing else
# -------------------------------------------------------------------------------------------------------------------

KEYS = ["v_min", "v_max", "payload", "payload_fraction", "p_max", "objective", "name", "margin", "K", "group_size", "seed",
        "sampler", "length", "width", "height", "mass", "nominal_mass", "preset", "overrides", "total_timesteps", "n_envs",
        "gamma", "net_arch", "bogus"]
TABLES = ["task", "catalog", "search", "body", "training", "extra"]
scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True),
    st.text(string.printable, max_size=8), st.sampled_from(["cot", "speed", "payload", "smoke", "quick", "default", "lhs"]),
)
values = st.recursive(scalars, lambda c: st.lists(c, max_size=3) | st.dictionaries(st.sampled_from(KEYS), c, max_size=3),
                      max_leaves=6)
documents = st.dictionaries(st.sampled_from(TABLES),
                            st.one_of(values, st.dictionaries(st.sampled_from(KEYS), values, max_size=6)), max_size=5)


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(documents)
def test_fuzz_spec_loader_only_spec_or_spec_error(doc):
    try:
        result = spec_from_dict(doc, "fuzz.toml")
    except SpecError as exc:
        assert exc.file == "fuzz.toml" and exc.field
        return
    assert isinstance(result, Spec)


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=200))
def test_fuzz_raw_text_only_spec_or_spec_error(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("fz") / "s.toml"
    path.write_text(text)
    try:
        assert isinstance(load_spec(path), Spec)
    except SpecError:
        pass


@pytest.mark.parametrize("line, message", [
    ('action_mode = "foo"', "training.overrides.action_mode = 'foo': unknown choice; allowed: 'increment' or 'target'"),
    ("action_mode = 3", "training.overrides.action_mode = 3: expected a string"),
    ("select_after = 5.0", "training.overrides.select_after = 5.0: out of range; allowed: a fraction of training in [0, 1]"),
    ("select_every = -3", "training.overrides.select_every = -3: out of range; allowed: an integer in [0, 100000]"),
])
def test_learning_overrides_are_validated(tmp_path, line, message):
    from glamdring_core.base.errors import SpecError
    from glamdring_core.spec.loader import load_spec

    path = tmp_path / "s.toml"
    path.write_text(f'[training]\npreset = "smoke"\n[training.overrides]\n{line}\n')
    with pytest.raises(SpecError, match=re.escape(message)):
        load_spec(path)


def test_learning_overrides_accept_their_edge_values(tmp_path):
    from glamdring_core.spec.loader import load_spec

    path = tmp_path / "s.toml"
    path.write_text('[training]\npreset = "smoke"\n[training.overrides]\naction_mode = "increment"\nselect_every = 0\nselect_after = 0.0\n')
    cfg = load_spec(path).training_config
    assert (cfg.action_mode, cfg.select_every, cfg.select_after) == ("increment", 0, 0.0)


@pytest.mark.parametrize("name", sorted(p.stem for p in Path(bundled_spec("default")).parent.glob("*.toml")))
def test_every_bundled_spec_round_trips_through_tomli_w(tmp_path, name):
    """``spec.resolved.toml`` (tomli-w) reads back as the same spec, for every bundled spec."""
    from glamdring_core.spec.resolved import dump_toml

    spec = load_spec(bundled_spec(name))
    text = dump_toml(spec_to_toml_dict(spec))
    again = tmp_path / "spec.resolved.toml"
    again.write_text(text)
    back = load_spec(again)
    assert {k: v for k, v in back.to_dict().items() if k != "source"} == \
        {k: v for k, v in spec.to_dict().items() if k != "source"}
