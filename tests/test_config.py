"""The case file: defaults, one-line errors naming the file and the key, --set overrides."""

import dataclasses
import re
import tomllib
import typing

import pytest

from igcbsph import config
from igcbsph.errors import CaseError

MINIMAL = """
[[fluid.region]]
shape = "circle"
radius = 0.2

[time]
dt = 1e-3
end = 0.01

[output]
every = 0.005
"""


def write(tmp_path, text, name="case.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def error(path, overrides=()):
    """The CaseError message of loading path; it must be one line naming the file."""
    with pytest.raises(CaseError) as info:
        config.load(path, overrides)
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(f"{path}:")
    return msg


def test_minimal_file_loads_with_defaults(tmp_path):
    cfg = config.load(write(tmp_path, MINIMAL))
    assert cfg.time.dt == 1e-3 and cfg.time.end == 0.01 and cfg.output.every == 0.005
    (region,) = cfg.fluid.region
    assert region.shape == "circle" and region.radius == 0.2
    assert region.velocity == (0.0, 0.0) and region.pressure == 0.0
    # every table not written takes its dataclass defaults
    for name in ("case", "domain", "physics", "kernel", "isph", "poisson", "shifting"):
        section = getattr(cfg, name)
        assert section == type(section)()
    assert cfg.fluid.spacing == 0.005 and cfg.fluid.density == 1000.0
    assert cfg.kernel.type == "quintic" and cfg.kernel.radius == 3.65
    assert cfg.physics.gravity == (0.0, -9.8)
    assert isinstance(cfg.fluid.spacing, float) and isinstance(cfg.poisson.max_iterations, int)
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.time.dt = 2.0


def test_integers_are_accepted_as_numbers(tmp_path):
    cfg = config.load(write(tmp_path, MINIMAL.replace("end = 0.01", "end = 1")))
    assert cfg.time.end == 1.0 and isinstance(cfg.time.end, float)


def test_unknown_key_suggests_the_near_one(tmp_path):
    msg = error(write(tmp_path, MINIMAL.replace("[time]", "[time]\ndtt = 1")))
    assert "time.dtt: unknown key" in msg and "did you mean 'dt'" in msg
    msg = error(write(tmp_path, MINIMAL.replace("radius = 0.2", "radis = 0.2")))
    assert "fluid.region[0].radis: unknown key" in msg and "did you mean 'radius'" in msg
    msg = error(write(tmp_path, MINIMAL + "\n[nonsense]\nx = 1\n"))
    assert "nonsense: unknown key" in msg and "did you mean" not in msg


@pytest.mark.parametrize(
    "old, new, key, words",
    [
        ("dt = 1e-3", 'dt = "fast"', "time.dt", "expected a number"),
        ("dt = 1e-3", "dt = true", "time.dt", "expected a number"),
        ("radius = 0.2", "radius = [0.2]", "fluid.region[0].radius", "expected a number"),
        ("[time]", "[poisson]\nmax_iterations = 2.5\n[time]", "poisson.max_iterations", "expected an integer"),
        ("[time]", "[domain]\nupper = [1.0]\n[time]", "domain.upper", "expected list of 2 numbers"),
        ("[time]", "[domain]\nperiodic = [1, 0]\n[time]", "domain.periodic[0]", "expected true or false"),
        ("[time]", "[kernel]\ntype = 3\n[time]", "kernel.type", "expected a string"),
    ],
)
def test_wrong_type(tmp_path, old, new, key, words):
    msg = error(write(tmp_path, MINIMAL.replace(old, new)))
    assert f"{key}: {words}" in msg


@pytest.mark.parametrize(
    "old, new, key, words",
    [
        ("[time]", "[fluid]\nspacing = -0.01\n[time]", "fluid.spacing", "must be > 0"),
        ("radius = 0.2", "radius = 0.0", "fluid.region[0].radius", "must be > 0"),
        ("dt = 1e-3", "dt = -1e-3", "time.dt", "must be > 0"),
        ("[time]", "[isph]\nbeta = 1.5\n[time]", "isph.beta", "must be in [0.0, 1.0]"),
        ("[time]", "[kernel]\nradius = 10.0\n[time]", "kernel.radius", "must be in [1.5, 6.0]"),
        ("[time]", "[kernel]\ntype = \"gauss\"\n[time]", "kernel.type", "'gauss' is not one of"),
    ],
)
def test_out_of_range(tmp_path, old, new, key, words):
    text = MINIMAL.replace(old, new)
    if "[fluid]" in new:  # [fluid] must come before its [[fluid.region]]
        text = "[fluid]\nspacing = -0.01\n" + MINIMAL
    msg = error(write(tmp_path, text))
    assert f"{key}: {words}" in msg


def test_cross_key_checks(tmp_path):
    msg = error(write(tmp_path, MINIMAL.replace("dt = 1e-3", "dt = 1.0")))
    assert "time" in msg and "dt must not exceed end" in msg
    msg = error(write(tmp_path, MINIMAL + "\n[domain]\nlower = [0.0, 0.0]\nupper = [1.0, -1.0]\n"))
    assert "domain" in msg and "upper must exceed lower" in msg


def test_malformed_toml(tmp_path):
    msg = error(write(tmp_path, MINIMAL.replace("dt = 1e-3", "dt = = 1e-3")))
    assert "malformed TOML" in msg and "line" in msg


@pytest.mark.parametrize("drop, key", [("dt = 1e-3\n", "time.dt"), ("end = 0.01\n", "time.end"),
                                       ("every = 0.005\n", "output.every")])
def test_missing_required_key(tmp_path, drop, key):
    msg = error(write(tmp_path, MINIMAL.replace(drop, "")))
    assert f"{key}: required key is missing" in msg


def test_missing_region_and_missing_file(tmp_path):
    text = MINIMAL.split("[time]")[1]
    msg = error(write(tmp_path, "[time]" + text))
    assert "fluid" in msg and "[[fluid.region]]" in msg
    msg = error(tmp_path / "nothing.toml")
    assert "not found" in msg
    msg = error(tmp_path)  # a folder is not a case file
    assert "is a folder, not a case file" in msg


@pytest.mark.parametrize(
    "formula, words",
    [('"x +"', "cannot evaluate formula"), ('"foo(x)"', "unknown name 'foo'"),
     ('"__import__(1)"', "unknown name '__import__'"), ('"log(x - 10)"', "non-finite")],
)
def test_bad_velocity_formula(tmp_path, formula, words):
    msg = error(write(tmp_path, MINIMAL.replace("radius = 0.2", f"radius = 0.2\nvelocity = [{formula}, 0.0]")))
    assert "fluid.region[0]" in msg and "velocity[0]" in msg and words in msg


def test_good_formulas_load(tmp_path):
    cfg = config.load(write(tmp_path, MINIMAL.replace("radius = 0.2", 'radius = 0.2\nvelocity = ["-100*x", "sin(pi*y)"]\npressure = "1e3*(1 - y)"')))
    assert cfg.fluid.region[0].velocity == ("-100*x", "sin(pi*y)")
    assert cfg.fluid.region[0].pressure == "1e3*(1 - y)"


# -- --set overrides ------------------------------------------------------------------------------
def test_overrides(tmp_path):
    path = write(tmp_path, MINIMAL)
    cfg = config.load(
        path,
        [
            "fluid.spacing=0.02",  # number
            "shifting.enabled=true",  # bool, in a table the file does not have
            "physics.gravity=[0, -1.5]",  # list
            "case.name=drop",  # bare string
            'case.description="a drop, quoted"',  # TOML string
            "fluid.region.0.radius=0.35",  # array-of-tables entry
            "time.end = 0.5",  # spaces around '='
            'fluid.region.0.velocity=["-x", "y"]',
        ],
    )
    assert cfg.fluid.spacing == 0.02
    assert cfg.shifting.enabled is True
    assert cfg.physics.gravity == (0.0, -1.5)
    assert cfg.case.name == "drop" and cfg.case.description == "a drop, quoted"
    assert cfg.fluid.region[0].radius == 0.35 and cfg.fluid.region[0].shape == "circle"
    assert cfg.time.end == 0.5
    assert cfg.fluid.region[0].velocity == ("-x", "y")


def test_parse_value():
    assert config.parse_value("3") == 3 and config.parse_value("2e-4") == 2e-4
    assert config.parse_value("true") is True
    assert config.parse_value("[1, 2.5]") == [1, 2.5]
    assert config.parse_value('"a b"') == "a b"
    assert config.parse_value("bicgstab") == "bicgstab"


@pytest.mark.parametrize(
    "item, words",
    [
        ("fluid.spacing=-0.01", "fluid.spacing: must be > 0"),
        ("fluid.spacng=0.01", "fluid.spacng: unknown key (did you mean 'spacing'?)"),
        ("time.dt=fast", "time.dt: expected a number"),
        ("shifting.enabled=1", "shifting.enabled: expected true or false"),
        ("fluid.region.0.radius=-1", "fluid.region[0].radius: must be > 0"),
        ("fluid.region.3.radius=1", "--set fluid.region.3.radius: '3' is not an index of 1 entries"),
        ("fluid.region.x=1", "'x' is not an index"),
        ("time.dt.x=1", "--set time.dt.x: 'time.dt' is not a table"),
        ("time.dt", "--set time.dt: expected KEY=VALUE"),
        ('fluid.region.0.velocity=["x +", 0]', "velocity[0]: cannot evaluate formula"),
    ],
)
def test_bad_overrides(tmp_path, item, words):
    msg = error(write(tmp_path, MINIMAL), [item])
    assert words in msg


def test_apply_override_on_a_plain_table():
    table = {"fluid": {"region": [{"radius": 1.0}, {"radius": 2.0}]}}
    config.apply_override(table, "fluid.region.1.radius", 3.0, "here")
    config.apply_override(table, "time.dt", 1e-3, "here")
    assert table == {"fluid": {"region": [{"radius": 1.0}, {"radius": 3.0}]}, "time": {"dt": 1e-3}}
    with pytest.raises(CaseError, match=r"^here: --set fluid.region.2.radius: '2' is not an index of 2 entries$"):
        config.apply_override(table, "fluid.region.2.radius", 3.0, "here")


# -- the commented defaults file ------------------------------------------------------------------
def test_defaults_text_is_toml_with_required_examples():
    text = config.defaults_text()
    table = tomllib.loads(text)
    # required keys are written with example values, not commented out
    assert table["time"]["dt"] > 0 and table["time"]["end"] >= table["time"]["dt"]
    assert table["output"]["every"] > 0
    # the region is an array of tables: written commented, as there is no default region
    assert "region" not in table["fluid"]
    assert "# [[fluid.region]]" in text
    # every key of every table is there with its documentation
    for name, section in typing.get_type_hints(config.Config).items():
        if not dataclasses.is_dataclass(section):
            continue  # arrays of tables ([[wall]], ...) have no defaults to print
        assert f"[{name}]" in text
        for key, t in typing.get_type_hints(section).items():
            if dataclasses.is_dataclass(t) or typing.get_origin(t) is tuple and dataclasses.is_dataclass(typing.get_args(t)[0]):
                continue
            field = next(f for f in dataclasses.fields(section) if f.name == key)
            if field.default is None:
                continue  # optional keys are written commented "(not set)"
            assert key in table[name], f"{name}.{key}"


def test_defaults_text_loads_once_a_region_is_added(tmp_path):
    text = config.defaults_text()
    msg = error(write(tmp_path, text))  # as printed: valid TOML, but no fluid region
    assert "[[fluid.region]]" in msg
    cfg = config.load(write(tmp_path, text + '\n[[fluid.region]]\nshape = "circle"\nradius = 0.2\ncenter = [0.5, 0.5]\n'))
    # and its values are exactly the schema defaults
    ref = config.load(write(tmp_path, MINIMAL.replace("dt = 1e-3", "dt = 0.0005").replace("end = 0.01", "end = 1.0")
                            .replace("every = 0.005", "every = 0.05").replace('radius = 0.2', 'radius = 0.2\ncenter = [0.5, 0.5]'),
                            "ref.toml"))
    assert cfg == ref


def test_defaults_text_uncommented_region_is_valid(tmp_path):
    """Uncommenting the key lines of the commented [[fluid.region]] block gives a valid case."""
    lines, inside = [], False
    for line in config.defaults_text().splitlines():
        inside = (inside or line.startswith("# [[fluid.region]]")) and line != ""
        m = re.match(r"^# (\[\[fluid\.region\]\].*|\w+ = .*)$", line) if inside else None
        lines.append(m.group(1) if m else line)
    cfg = config.load(write(tmp_path, "\n".join(lines)))
    assert cfg.fluid.region == (config.Region(),)
