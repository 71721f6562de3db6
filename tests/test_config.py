"""Config loading: every error names the file, the line and the dotted key."""

from __future__ import annotations

from pathlib import Path

import pytest

from femdem_cli.config.base import load_config
from femdem_cli.config.dem_biaxial import DemBiaxialConfig
from femdem_cli.config.revs import GenerateConfig
from femdem_cli.errors import InputError

GOOD = """count: 4
n_particles: 50
seed: 3
dem:
  kappa: 1000
  friction: 0.5
preparation:
  LE: 2
"""


def write(tmp_path, text, name="c.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def error_of(path, model=GenerateConfig, overrides=None):
    with pytest.raises(InputError) as exc:
        load_config(path, model, overrides)
    return str(exc.value)


def test_good_config_and_defaults(tmp_path):
    cfg = load_config(write(tmp_path, GOOD), GenerateConfig)
    assert (cfg.count, cfg.n_particles, cfg.seed) == (4, 50, 3)
    assert cfg.dem.kt_over_kn == 1.0 and cfg.radius_ratio == 2.5


def test_unknown_key_names_file_line_and_key(tmp_path):
    p = write(tmp_path, GOOD.replace("  friction: 0.5", "  frictoin: 0.5"))
    msg = error_of(p)
    assert f"{p}:6: dem.frictoin: unknown key" in msg


@pytest.mark.parametrize("line,value,key,lineno", [
    ("count: 4", "count: -1", "count", 1),
    ("count: 4", "count: many", "count", 1),
    ("  LE: 2", "  LE: 7", "preparation.LE", 8),
])
def test_wrong_type_or_range(tmp_path, line, value, key, lineno):
    p = write(tmp_path, GOOD.replace(line, value))
    msg = error_of(p)
    assert msg.startswith(f"{p}:{lineno}: {key}:")


def test_radius_ratio_below_one(tmp_path):
    p = write(tmp_path, GOOD + "radius_ratio: 0.5\n")
    assert f"{p}:9: radius_ratio:" in error_of(p)


def test_inertial_number_must_be_positive(tmp_path):
    p = write(tmp_path, "IN: 0\n", "bx.yaml")
    assert f"{p}:1: IN:" in error_of(p, DemBiaxialConfig)


def test_missing_and_unparsable_files(tmp_path):
    assert "config file not found" in error_of(tmp_path / "nope.yaml")
    p = write(tmp_path, "count: [1, 2\n")
    assert error_of(p).startswith(f"{p}:")
    p = write(tmp_path, "- a\n- b\n")
    assert "must be a mapping" in error_of(p)


def test_set_overrides_parse_yaml_and_are_validated(tmp_path):
    p = write(tmp_path, GOOD)
    cfg = load_config(p, GenerateConfig, ["dem.friction=0.3", "executor.workers=3"])
    assert cfg.dem.friction == 0.3 and cfg.executor.workers == 3
    bx = load_config(write(tmp_path, "IN: 1.0e-4\n", "b.yaml"), DemBiaxialConfig,
                     ['labels=["CN-A", "RS-B"]'])
    assert bx.labels == ["CN-A", "RS-B"]
    msg = error_of(p, overrides=["dem.frictoin=0.3"])
    assert msg.startswith("--set dem.frictoin=0.3: dem.frictoin: unknown key")
    assert "--set count=-2" in error_of(p, overrides=["count=-2"])
    assert "expected dotted.key=value" in error_of(p, overrides=["count"])


ROOT_CONFIGS = Path(__file__).resolve().parents[1] / "configs"
SIX = ["PF-A", "PF-B", "CN-A", "CN-B", "RS-A", "RS-B"]


def shipped(pattern):
    from femdem_cli.config.base import read_yaml
    from femdem_cli.config.kinds import model_for

    out = {}
    for p in sorted(ROOT_CONFIGS.glob(pattern)):
        model = model_for(None, read_yaml(p)[0])
        assert model is not None, f"{p}: which experiment it is for cannot be told from its keys"
        out[p.relative_to(ROOT_CONFIGS).as_posix()] = load_config(p, model)
    return out


def test_every_shipped_config_validates_and_is_recognised():
    every = shipped("**/*.yaml")
    on_disk = {p.relative_to(ROOT_CONFIGS).as_posix() for p in ROOT_CONFIGS.rglob("*.yaml")}
    assert set(every) == on_disk and len(on_disk) >= 10
    # the built-in demo config the package ships is the one in configs/
    from femdem_cli.commands.demo import builtin_demo_config

    assert builtin_demo_config().read_text() == (ROOT_CONFIGS / "demo.yaml").read_text()


def test_paper_configs_hold_the_papers_values():
    cfg = shipped("paper/*.yaml")
    revs = cfg["paper/revs.yaml"]  # paper Table II and section 3.2
    assert (revs.count, revs.n_particles, revs.seed, revs.radius_ratio) == (24, 400, 2016, 2.5)
    assert (revs.dem.kappa, revs.dem.kt_over_kn, revs.dem.friction, revs.dem.damping) == \
        (1000.0, 1.0, 0.5, 0.95)
    assert (revs.preparation.IN, revs.preparation.LE, revs.pressure) == (1.0e-3, 2, 1.0)
    bx = cfg["paper/dem_biaxial.yaml"]  # paper section 5.1
    assert bx.labels == SIX and bx.IN == 1.0e-4 and bx.max_axial_strain == 0.08
    assert bx.lateral == "constant_stress" and bx.revs == "results/paper/selected.h5"
    fems = {k: v for k, v in cfg.items() if k.startswith("paper/fem_")}
    assert len(fems) >= 13
    for name, fe in fems.items():  # paper Table A.4 but the convergence criterion
        assert fe.material.kind == "dem", name
        assert (fe.mesh.nx, fe.mesh.ny, fe.mesh.width, fe.mesh.height) == (5, 10, 1.0, 2.0), name
        assert (fe.dem.IN, fe.dem.LE, fe.fem.tangent.PM, fe.dem.min_iterations) == \
            (1.0e-4, 2, 1.5e-5, 10000), name
        # ours (docs/reproduction.md): E_D 0.01 stalls at the peak; E_F alone, relaxed corrections
        assert (fe.fem.ED, fe.fem.EF, fe.fem.acceleration) == (None, 0.005, "aitken"), name
        assert fe.loading.max_axial_strain == 0.08 and fe.loading.confining_pressure == 1.0, name
        kind = name.removeprefix("paper/fem_").removesuffix(".yaml").split("_")[0]
        assert fe.pattern.kind == kind, name
        assert str(fe.revs) == "results/paper/selected.h5", name
        assert str(fe.ranking) == "results/paper/dem_biaxial.h5", name
    assert fems["paper/fem_imperfection.yaml"].pattern.labels == ["CN-B", "CN-A"]
    for lab in SIX:
        assert fems[f"paper/fem_homogeneous_{lab}.yaml"].pattern.labels == [lab]


def test_smoke_and_demo_configs_are_toy_sized():
    cfg = shipped("smoke/*.yaml")
    revs = cfg["smoke/revs.yaml"]
    assert revs.count >= 6 and revs.n_particles <= 50 and revs.executor.kind == "serial"
    bx = cfg["smoke/dem_biaxial.yaml"]
    assert bx.max_axial_strain <= 0.01 and set(bx.labels) <= set(SIX)
    el, nh = cfg["smoke/fe_elastic.yaml"], cfg["smoke/fe_neo_hookean.yaml"]
    assert (el.material.kind, el.material.E, el.material.nu) == ("linear_elastic", 400.0, 0.2)
    assert (nh.material.kind, nh.material.E, nh.material.nu) == ("neo_hookean", 400.0, 0.3)
    assert nh.loading.platens == "rough" and el.loading.platens == "smooth"
    for name in ("smoke/fem_homogeneous.yaml", "smoke/fem_imperfection.yaml"):
        fe = cfg[name]
        assert fe.material.kind == "dem" and fe.mesh.nx * fe.mesh.ny <= 6, name
        assert fe.loading.max_axial_strain <= 0.01, name
    demo = shipped("demo.yaml")["demo.yaml"]
    assert demo.generate.count >= 6  # select needs six distinct REVs
    assert demo.dem_biaxial.labels == SIX and demo.out == "results/demo"
    # FEM×DEM on the demo's REVs: the weak one alone, and one weak element in the strong one
    assert demo.fem_homogeneous.pattern.labels == ["weak"]
    assert demo.fem_imperfection.pattern.labels == ["strong", "weak"]
    for fe in (demo.fem_homogeneous, demo.fem_imperfection):
        assert fe.material.kind == "dem" and fe.mesh.nx * fe.mesh.ny <= 8
    assert demo.sweep.experiment == "fem-biaxial" and isinstance(demo.sweep.base, dict)


@pytest.mark.parametrize("text", ["", "# nothing but a comment\n", "---\n"])
def test_empty_config_exits_instead_of_running_the_defaults(tmp_path, text):
    p = write(tmp_path, text)
    msg = error_of(p)
    assert msg.startswith(f"{p}: the config is empty")


def test_duplicate_key_names_both_lines(tmp_path):
    p = write(tmp_path, GOOD + "dem:\n  friction: 0.1\n")
    assert error_of(p) == f"{p}:9: dem: duplicate key (first given at line 4)"
    p = write(tmp_path, GOOD.replace("  friction: 0.5", "  friction: 0.5\n  friction: 0.2"))
    assert error_of(p) == f"{p}:7: dem.friction: duplicate key (first given at line 6)"


@pytest.mark.parametrize("line,value,key,lineno", [
    ("  friction: 0.5", "  friction: .nan", "dem.friction", 6),
    ("  kappa: 1000", "  kappa: .inf", "dem.kappa", 5),
    ("seed: 3", "seed: 3\npressure: -.inf", "pressure", 4),
])
def test_every_float_is_finite(tmp_path, line, value, key, lineno):
    p = write(tmp_path, GOOD.replace(line, value))
    assert error_of(p).startswith(f"{p}:{lineno}: {key}: Input should be a finite number")


def test_non_finite_float_in_another_experiment_and_in_an_override(tmp_path):
    from femdem_cli.config.fem_biaxial import FemBiaxialConfig

    p = write(tmp_path, "name: x\nloading: {confining_pressure: .nan}\n", "fe.yaml")
    assert error_of(p, FemBiaxialConfig).startswith(f"{p}:2: loading.confining_pressure:")
    bx = write(tmp_path, "IN: 1.0e-4\n", "b.yaml")
    assert error_of(bx, DemBiaxialConfig, ["max_axial_strain=.nan"]).startswith(
        "--set max_axial_strain=nan: max_axial_strain: Input should be a finite number")


@pytest.mark.parametrize("line,value,key,lineno", [
    ("count: 4", "count: yes", "count", 1),            # YAML 1.1 reads yes as True: not 1 REV
    ("  kappa: 1000", "  kappa: true", "dem.kappa", 5),
    ("  LE: 2", "  LE: false", "preparation.LE", 8),
])
def test_booleans_are_not_numbers(tmp_path, line, value, key, lineno):
    p = write(tmp_path, GOOD.replace(line, value))
    assert error_of(p) == f"{p}:{lineno}: {key}: a boolean ({value.split(': ')[1] in ('yes', 'true')}) " \
                          "is not accepted here; give a number"


def test_booleans_stay_accepted_where_a_boolean_is_meant(tmp_path):
    p = write(tmp_path, GOOD.replace("  friction: 0.5", "  friction: 0.5\n  f_dt: 0.4\n  allow_unstable: true"))
    assert load_config(p, GenerateConfig).dem.allow_unstable is True
    bx = write(tmp_path, "IN: 1.0e-4\nlabels: [CN-A]\n", "b.yaml")
    assert load_config(bx, DemBiaxialConfig, ["executor.workers=3"]).executor.workers == 3
    with pytest.raises(InputError, match="labels"):  # a list of labels of booleans
        load_config(bx, DemBiaxialConfig, ["labels=[yes]"])


def test_every_shipped_config_states_its_scale():
    """'Model no more than a scene needs': a config says what it costs before anyone runs it."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    paths = sorted(root.glob("configs/**/*.yaml"))
    assert len(paths) > 50
    missing = [str(p.relative_to(root)) for p in paths
               if not any(line.startswith("#") and "Scale:" in line
                          for line in p.read_text().splitlines())]
    assert missing == []
