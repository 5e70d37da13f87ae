"""Tests of the typed, validated walking configuration in biped_drake.config."""

import dataclasses
import json

import pytest

from biped_drake import model_path
from biped_drake.config import (
    ConfigError,
    ContactConfig,
    GaitConfig,
    PostureConfig,
    WalkConfig,
    config_to_dict,
    dump_config,
    load_config,
)


def test_defaults_are_the_papers_values():
    """The default config is valid and holds the paper's SIMULATION RESULTS parameters."""
    c = WalkConfig()
    c.validate()
    assert c.gait.velocity == 0.25  # [m/s]
    assert c.gait.step_period == 0.5  # [s/step]
    assert c.gait.double_support == 0.05  # [s]
    assert c.gait.poles == [0.3, 0.3, 0.3]  # phi(z) = (z - 0.3)^3
    assert c.gait.start_time == 1.0  # initial COM movement in [0, 1] s
    assert c.model == "biped20.urdf"
    assert c.time_step == 2.0**-10
    assert c.control_period == 4 * c.time_step  # control_ticks = 4 (upper layer at ~3.9 ms)
    assert c.plant == "impulse" and c.meshcat is False


def test_time_step_makes_the_step_period_an_exact_tick_count():
    """0.5 s / 2**-10 s is exactly 512 (binary-exact periods, drake#15021)."""
    c = WalkConfig()
    assert c.gait.step_period / c.time_step == 512.0


def test_yaml_round_trip_preserves_every_field(tmp_path):
    """dump_config then load_config gives back an equal config, bit for bit."""
    c = WalkConfig(
        model="biped14.urdf",
        duration=7.5,
        time_step=2.0**-11,
        control_ticks=2,
        gait=GaitConfig(
            velocity=0.31, step_period=0.45, poles=[0.1, 0.2, -0.3], first_support="left"
        ),
        posture=PostureConfig(kp_com=[1.0, 2.0, 3.0], weights=[1, 2, 3, 4, 5, 6], eps=1e-4),
        contact=ContactConfig(friction=0.55, restitution=0.2),
        plant="drake",
        meshcat=True,
    )
    path = tmp_path / "c.yaml"
    path.write_text(dump_config(c))
    back = load_config(path)
    assert back == c
    assert back.time_step == 2.0**-11  # exact in binary and in decimal text


def test_partial_yaml_keeps_other_defaults(tmp_path):
    """A YAML file with a few fields overrides only those; nested sections merge field-wise."""
    path = tmp_path / "c.yaml"
    path.write_text("duration: 3\ngait:\n  velocity: 0.3\n")
    c = load_config(path)
    assert c.duration == 3.0 and isinstance(c.duration, float)
    assert c.gait.velocity == 0.3
    assert c.gait.step_period == 0.5 and c.posture == PostureConfig()


def test_load_config_defaults_argument_is_not_mutated(tmp_path):
    """load_config(path, defaults) starts from defaults without changing them."""
    base = WalkConfig(duration=4.0)
    path = tmp_path / "c.yaml"
    path.write_text("gait: {velocity: 0.2}\n")
    c = load_config(path, defaults=base)
    assert c.duration == 4.0 and c.gait.velocity == 0.2
    assert base.gait.velocity == 0.25


def test_empty_yaml_gives_defaults(tmp_path):
    """An empty (or comment-only) file is the default config."""
    path = tmp_path / "c.yaml"
    path.write_text("# nothing\n")
    assert load_config(path) == WalkConfig()


def _set(path: str, value):
    """Return a modifier that sets a dotted field of a WalkConfig."""

    def modify(c):
        obj = c
        *parents, last = path.split(".")
        for p in parents:
            obj = getattr(obj, p)
        setattr(obj, last, value)

    return modify


INVALID = [  # (dotted field set, bad value, field named in the error)
    ("model", "", "model"),
    ("model", 3, "model"),
    ("duration", 0.0, "duration"),
    ("duration", -1.0, "duration"),
    ("duration", float("nan"), "duration"),
    ("duration", "10", "duration"),
    ("time_step", 0.0, "time_step"),
    ("time_step", 0.1, "time_step"),
    ("control_ticks", 0, "control_ticks"),
    ("control_ticks", 1.0, "control_ticks"),
    ("control_ticks", True, "control_ticks"),
    ("control_ticks", 100, "control_ticks"),  # 100 * 2**-10 s > step_period / 10
    ("plant", "mujoco", "plant"),
    ("verify_every", -1, "verify_every"),
    ("contact.interior_point", 1, "contact.interior_point"),
    ("contact.interior_point", "yes", "contact.interior_point"),
    ("verify_every", 1.5, "verify_every"),
    ("verify_every", True, "verify_every"),
    ("meshcat", 1, "meshcat"),
    ("gait.velocity", -0.01, "gait.velocity"),
    ("gait.velocity", 0.61, "gait.velocity"),
    ("gait.velocity", float("inf"), "gait.velocity"),
    ("gait.step_period", 0.29, "gait.step_period"),
    ("gait.step_period", 1.01, "gait.step_period"),
    ("gait.double_support", -0.01, "gait.double_support"),
    ("gait.double_support", 0.25, "gait.double_support"),  # = step_period / 2
    ("gait.step_width", 0.0, "gait.step_width"),
    ("gait.swing_height", 0.0, "gait.swing_height"),
    ("gait.start_time", -0.1, "gait.start_time"),
    ("gait.poles", [0.3, 0.3], "gait.poles"),
    ("gait.poles", [0.3, 1.0, 0.3], "gait.poles[1]"),
    ("gait.poles", [0.3, 0.3, -1.2], "gait.poles[2]"),
    ("gait.poles", "0.3", "gait.poles"),
    ("gait.com_height", -0.1, "gait.com_height"),
    ("gait.com_height", 0.01, "gait.com_height"),
    ("gait.max_step_length", 0.0, "gait.max_step_length"),
    ("gait.max_step_length", 0.1, "gait.velocity"),  # 0.25 m/s * 0.5 s = 0.125 m > 0.1 m
    ("gait.first_support", "both", "gait.first_support"),
    ("posture.kp_com", [64.0, 64.0], "posture.kp_com"),
    ("posture.kd_com", [16.0, -1.0, 30.0], "posture.kd_com[1]"),
    ("posture.kp_att", [225.0, 225.0, float("nan")], "posture.kp_att[2]"),
    ("posture.kd_att", [30.0, 30.0, "x"], "posture.kd_att[2]"),
    ("posture.weights", [1.0, 1.0, 1.0, 1.0, 1.0, 0.0], "posture.weights[5]"),
    ("posture.eps", 0.0, "posture.eps"),
    ("posture.zmp_margin", -0.001, "posture.zmp_margin"),
    ("posture.zmp_margin", 0.05, "posture.zmp_margin"),  # = half the 0.1 m sole width
    ("posture.yaw_friction", -0.01, "posture.yaw_friction"),
    ("posture.terrain_zmp_margin", 0.05, "posture.terrain_zmp_margin"),
    ("posture.terrain_double_support_box", [0.05], "posture.terrain_double_support_box"),
    ("posture.terrain_double_support_box", [0.05, 0.0], "posture.terrain_double_support_box[1]"),
    ("contact.friction", 0.0, "contact.friction"),
    ("contact.restitution", 1.5, "contact.restitution"),
    ("posture.friction_margin", 0.0, "posture.friction_margin"),
    ("posture.friction_margin", 1.1, "posture.friction_margin"),
    ("terrain", "slope:60", "terrain"),
    ("terrain", "ice", "terrain"),
    ("terrain", 5, "terrain"),
    ("time_step", 0.01, "time_step"),
]


@pytest.mark.parametrize(
    ("path", "value", "field"), INVALID, ids=[f"{p}={v!r}" for p, v, _ in INVALID]
)
def test_invalid_field_raises_naming_it(path, value, field):
    """Every invalid value makes validate() raise ConfigError (a ValueError) naming the field."""
    c = WalkConfig()
    _set(path, value)(c)
    with pytest.raises(ValueError, match=r"^" + field.replace("[", r"\[").replace("]", r"\]")) as e:
        c.validate()
    assert isinstance(e.value, ConfigError) and e.value.field == field


@pytest.mark.parametrize(
    ("cls", "kwargs", "field"),
    [
        (GaitConfig, {"velocity": -1.0}, "gait.velocity"),
        (PostureConfig, {"eps": -1.0}, "posture.eps"),
        (ContactConfig, {"restitution": -0.5}, "contact.restitution"),
        (WalkConfig, {"duration": -2.0}, "duration"),
        (WalkConfig, {"gait": "fast"}, "gait"),
    ],
)
def test_construction_validates(cls, kwargs, field):
    """Constructing a config dataclass with a bad value raises at once (__post_init__)."""
    with pytest.raises(ConfigError) as e:
        cls(**kwargs)
    assert e.value.field == field


def test_tuples_become_float_lists():
    """Sequences given as tuples are stored as lists of float (so yaml_dump_typed accepts them)."""
    g = GaitConfig(poles=(0, 0.1, 0.2))
    assert g.poles == [0.0, 0.1, 0.2] and all(isinstance(p, float) for p in g.poles)
    assert "poles: [0.0, 0.1, 0.2]" in dump_config(WalkConfig(gait=g))


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ("velocity: 0.3\n", "velocity"),  # belongs under gait:
        ("gait:\n  speed: 0.3\n", "gait.speed"),
        ("posture: {kp: [1, 2, 3]}\n", "posture.kp"),
    ],
)
def test_unknown_yaml_key_is_a_clear_error(tmp_path, text, field):
    """An unknown key raises ConfigError naming it (dotted), the file and the known fields."""
    path = tmp_path / "c.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match="unknown field") as e:
        load_config(path)
    assert e.value.field == field
    assert str(path) in str(e.value) and "known fields" in str(e.value)


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ("gait: {velocity: abc}\n", "gait.velocity"),
        ("gait: {velocity: -1}\n", "gait.velocity"),
        ("control_ticks: 1.5\n", "control_ticks"),
        ("meshcat: 1\n", "meshcat"),
        ("plant: 3\n", "plant"),
        ("gait: {poles: [0.3, x, 0.3]}\n", "gait.poles"),
        ("gait: 3\n", "gait"),
    ],
)
def test_bad_yaml_value_names_field_and_file(tmp_path, text, field):
    """A bad value in a YAML file raises ConfigError naming the field and the file."""
    path = tmp_path / "c.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as e:
        load_config(path)
    assert e.value.field == field and str(path) in str(e.value)


@pytest.mark.parametrize("text", ["- 1\n- 2\n", "a: [\n", "just a string\n"])
def test_malformed_yaml_file_is_a_clear_error(tmp_path, text):
    """A file that is not a YAML mapping raises ConfigError naming the file."""
    path = tmp_path / "c.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as e:
        load_config(path)
    assert e.value.field == str(path)


def test_missing_config_file(tmp_path):
    """A missing config file raises FileNotFoundError naming it."""
    with pytest.raises(FileNotFoundError, match="nope.yaml"):
        load_config(tmp_path / "nope.yaml")


def test_model_file_resolution(tmp_path, monkeypatch):
    """model_file(): a shipped name resolves to model_path; a path to itself; else an error."""
    assert WalkConfig().model_file() == model_path("biped20.urdf")
    own = tmp_path / "mine.urdf"
    own.write_text("<robot name='x'/>")
    assert WalkConfig(model=str(own)).model_file() == own.resolve()
    monkeypatch.chdir(tmp_path)
    assert WalkConfig(model="mine.urdf").model_file() == own.resolve()  # relative to the cwd
    with pytest.raises(FileNotFoundError, match="model: 'nope.urdf'"):
        WalkConfig(model="nope.urdf").model_file()


def test_config_to_dict_is_json_serializable():
    """config_to_dict gives nested plain dicts that json.dumps accepts and that rebuild it."""
    c = WalkConfig()
    d = config_to_dict(c)
    json.dumps(d, allow_nan=False)
    assert d["gait"]["velocity"] == 0.25
    rebuilt = WalkConfig(
        **{
            **d,
            "gait": GaitConfig(**d["gait"]),
            "posture": PostureConfig(**d["posture"]),
            "contact": ContactConfig(**d["contact"]),
        }
    )
    assert rebuilt == c


def test_replace_revalidates():
    """dataclasses.replace runs __post_init__, so a bad replacement raises."""
    with pytest.raises(ConfigError, match="^duration"):
        dataclasses.replace(WalkConfig(), duration=0.0)


def test_the_contact_box_is_the_papers_on_flat_ground_and_tighter_on_known_terrain():
    """PostureConfig.contact_box: zmp_margin and one box on flat ground (the paper's walk);
    terrain_zmp_margin and the double-support box on known terrain; a box that does not fit
    the sole is a ConfigError naming its field."""
    p = WalkConfig().posture
    assert p.contact_box(0.1, 0.05, False) == (pytest.approx((0.09, 0.04)), None)
    box, double = p.contact_box(0.1, 0.05, True)
    assert box == pytest.approx((0.08, 0.03)) and double == (0.05, 0.025)
    p.terrain_double_support_box = None
    assert p.contact_box(0.1, 0.05, True)[1] is None
    p.terrain_double_support_box = [0.09, 0.02]  # longer than the 0.08 m single-support box
    with pytest.raises(ConfigError, match="posture.terrain_double_support_box"):
        p.contact_box(0.1, 0.05, True)
    p.terrain_zmp_margin = 0.049
    with pytest.raises(ConfigError, match="posture.terrain_zmp_margin"):
        p.contact_box(0.1, 0.04, True)  # a 0.08 m wide sole: no box left
