"""The second gradient through the runner (seconds, linear elastic law, rough platens so that
the specimen barrels and strain gradients cost energy): checkpoint and resume bitwise in both
schemes, its fields in the result, and the config's bad values."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from femdem_cli.config.base import dump_config, load_config
from femdem_cli.config.fem_biaxial import FemBiaxialConfig
from femdem_cli.errors import RunFailed
from femdem_cli.experiments.fem_biaxial import run_fem_biaxial
from femdem_cli.io.fem_file import OPTIONAL_FIELD_KEYS, read_fem
from femdem_cli.io.xdmf import xdmf_paths

from tests.fem.conftest import same_results
from tests.fem.test_cli_fem import invoke, run_and_cut, write_cfg

ROOT = Path(__file__).resolve().parents[2]
SMOKE = ROOT / "configs" / "smoke" / "fe_elastic.yaml"
REG = {"kind": "second_gradient", "D": 0.01, "r": 4000.0}


def config(tmp_path, name="c.yaml", scheme="implicit", reg=REG, **explicit) -> FemBiaxialConfig:
    d = yaml.safe_load(SMOKE.read_text())
    d["mesh"].update(nx=2, ny=4)
    d["loading"].update(platens="rough", max_axial_strain=explicit.pop("strain", 0.004))
    d["fem"]["checkpoint_every"] = 0.0
    if reg is not None:
        d["fem"]["regularisation"] = reg
    if scheme == "explicit":
        d["fem"].update(scheme="explicit", explicit={"transit_strain": 1e-3, "ramp_transits": 2,
                                                    "row_every": 5e-4, **explicit})
    p = tmp_path / name
    p.write_text(yaml.safe_dump(d))
    return load_config(p, FemBiaxialConfig)


def test_explicit_budget_stop_resumes_bitwise_with_the_second_gradient(tmp_path):
    whole = tmp_path / "whole.h5"
    run_fem_biaxial(config(tmp_path, scheme="explicit"), whole)
    ref = read_fem(whole)
    assert ref.status == "completed"
    # the regularisation's fields, every row, and a barrelled specimen has strain gradients
    for k in OPTIONAL_FIELD_KEYS:
        assert len(ref.fields[k]) == ref.n_steps, k
    assert np.abs(ref.fields["gp_sg_tau"][-1]).max() > 0
    total = int(ref.attrs["macro_steps_total"])
    out = tmp_path / "cut.h5"
    with pytest.raises(RunFailed, match="budget_reached"):
        run_fem_biaxial(config(tmp_path, scheme="explicit", max_macro_steps=total // 2), out)
    assert 1 < read_fem(out).n_steps < ref.n_steps
    # resumed on threads: where the work runs changes no bit (the regularisation is FE-side)
    more = config(tmp_path, "more.yaml", scheme="explicit", max_macro_steps=10 * total)
    more.executor.kind, more.executor.workers = "threads", 2
    run_fem_biaxial(more, out, resume=True)
    back = read_fem(out)
    assert back.status == "completed" and same_results(ref, back) == []
    assert sorted(back.fields) == sorted(ref.fields)


def test_implicit_interrupted_run_resumes_bitwise_with_the_second_gradient(tmp_path):
    cfg = config(tmp_path)
    ref, out = run_and_cut(cfg, tmp_path)
    # on threads: where the work runs changes no bit (the regularisation is FE-side)
    elsewhere = config(tmp_path, "t.yaml")
    elsewhere.executor.kind, elsewhere.executor.workers = "threads", 3
    assert run_fem_biaxial(elsewhere, out, resume=True) == "completed"
    a, b = read_fem(ref), read_fem(out)
    assert same_results(a, b) == [] and "gp_sg_misfit" in b.fields


def test_the_second_gradient_stiffens_a_barrelling_specimen_only(tmp_path):
    """Rough platens barrel the specimen (a strain gradient): the regularised one carries more
    load; smooth platens keep it homogeneous, and the regularisation changes nothing there
    beyond round-off."""
    q = {}
    for platens in ("rough", "smooth"):
        for name, reg in (("plain", None), ("sg", REG)):
            cfg = config(tmp_path, f"{platens}{name}.yaml", reg=reg)
            cfg.loading.platens = platens
            out = tmp_path / f"{platens}{name}.h5"
            run_fem_biaxial(cfg, out)
            q[platens, name] = read_fem(out).steps["q_over_p"][-1]
    assert q["rough", "sg"] > q["rough", "plain"] * (1 + 1e-4)
    assert q["smooth", "sg"] == pytest.approx(q["smooth", "plain"], rel=1e-10)


def test_kind_none_leaves_the_stored_config_as_it_was(tmp_path):
    """The default is left out of the stored config text: results written before the key
    existed resume, and today's default runs store the same text."""
    text = dump_config(config(tmp_path, reg=None))
    assert "regularisation" not in text
    assert "regularisation" in dump_config(config(tmp_path, "r.yaml"))


def test_the_sidecar_carries_the_second_gradient_fields(tmp_path):
    """v as a tensor, |v − ∇u| and |τ| on both grids, the Gauss points' own values (element
    means on the mesh); a run without the regularisation has none of them."""
    import xml.etree.ElementTree as ET

    import h5py

    for name, reg in (("x", REG), ("plain", None)):
        out = tmp_path / f"{name}.h5"
        run_fem_biaxial(config(tmp_path, f"{name}.yaml", reg=reg), out)
        xml, data = xdmf_paths(out)
        grids = [g for g in ET.parse(xml).iter("Grid") if g.get("GridType") == "Uniform"]
        names = {a.get("Name"): a.get("AttributeType") for a in grids[-1].iter("Attribute")}
        if reg is None:
            assert not any(n.startswith("sg_") for n in names)
            continue
        assert names["sg_v"] == "Tensor" and names["sg_misfit"] == names["sg_tau_norm"] == "Scalar"
        res = read_fem(out)
        k = res.n_steps - 1
        with h5py.File(data, "r") as f:
            mis = f[f"rows/{k}/gauss_points/sg_misfit"][()]
            v9 = f[f"rows/{k}/gauss_points/sg_v"][()].reshape(-1, 3, 3)
            cell = f[f"rows/{k}/mesh/sg_tau_norm"][()]
        assert np.array_equal(mis, res.fields["gp_sg_misfit"][k])
        assert np.array_equal(v9[:, :2, :2], res.fields["gp_sg_v"][k])
        tau = np.sqrt(np.sum(res.fields["gp_sg_tau"][k].reshape(len(mis), -1) ** 2, axis=1))
        assert np.allclose(cell, tau.reshape(-1, 4).mean(axis=1), rtol=1e-14)


@pytest.mark.parametrize("reg,key", [
    ({"kind": "second_gradient", "D": -0.1, "r": 100.0}, "fem.regularisation.D"),
    ({"kind": "second_gradient", "D": 0.1, "r": 0.0}, "fem.regularisation.r"),
    ({"kind": "second_gradient", "D": 0.1, "r": -5.0}, "fem.regularisation.r"),
    ({"kind": "second_gradient", "D": 0.1}, "fem.regularisation.r"),
    ({"kind": "none", "D": 0.1}, "fem.regularisation.D"),
    ({"kind": "third_gradient"}, "fem.regularisation.kind"),
])
def test_bad_regularisation_values_exit_2_naming_the_key(tmp_path, reg, key):
    r = invoke("fem-biaxial", write_cfg(tmp_path, **{"fem.regularisation": reg}), "--out",
               tmp_path / "x.h5")
    assert r.exit_code == 2, r.output
    assert key in r.output and len(r.output.strip().splitlines()) == 1, r.output
    assert not (tmp_path / "x.h5").exists()


def test_a_penalty_below_the_measured_bound_is_warned_and_recorded(tmp_path):
    """r < 50 |H| (the bar's measured 1 % bound) warns, naming the key, and the file keeps
    the warning; the run still completes (a weak penalty is a valid, if other, model)."""
    from femdem_cli.experiments.advice import penalty_warning

    assert penalty_warning(config(tmp_path)) is None               # r = 4000 > 50 x 444/20
    cfg = config(tmp_path, "weak.yaml", reg={**REG, "r": 100.0})
    w = penalty_warning(cfg)
    assert w.startswith("fem.regularisation.r = 100 is below 1111")
    out = tmp_path / "weak.h5"
    run_fem_biaxial(cfg, out)
    res = read_fem(out)
    assert res.status == "completed" and w in str(res.attrs["warnings"])
    soft = {"kind": "softening_plasticity", "E": 1000.0, "nu": 0.3, "yield_stress": 2.0,
            "softening_modulus": 20.0, "residual_yield_stress": 1.0}
    cfg = FemBiaxialConfig.model_validate({**config(tmp_path).model_dump(mode="json"),
                                          "material": soft})
    # |H| = G S / (3G − S) = 6.784: the bound is 339
    assert "below 339.2" in penalty_warning(cfg.model_copy(update={"fem": cfg.fem.model_copy(
        update={"regularisation": cfg.fem.regularisation.model_copy(update={"r": 300.0})})}))
    assert penalty_warning(cfg) is None


def test_a_band_the_mesh_cannot_resolve_or_the_specimen_cannot_hold_is_warned(tmp_path):
    """The band's FWHM π √(D/|H|) against two elements and the specimen's width: the study's
    D = 0.06 with the study's softening law (S 40: |H| = G S/(3G − S) = 13.8, FWHM 0.207, the
    docs' 0.208) warns on 5 × 10 (elements 0.2) and not on 20 × 40 (0.05); a D whose band is
    wider than the specimen warns too."""
    import math

    from femdem_cli.experiments.advice import band_width_warning

    soft = {"kind": "softening_plasticity", "E": 1000.0, "nu": 0.3, "yield_stress": 2.0,
            "softening_modulus": 40.0, "residual_yield_stress": 1.0}
    base = {**config(tmp_path).model_dump(mode="json"), "material": soft}

    def cfg(nx, ny, D):
        return FemBiaxialConfig.model_validate({
            **base, "mesh": {**base["mesh"], "nx": nx, "ny": ny},
            "fem": {**base["fem"], "regularisation": {**REG, "D": D, "r": 1000.0}}})

    g = 1000.0 / 2.6
    fwhm = math.pi * math.sqrt(0.06 / (g * 40.0 / (3 * g - 40.0)))    # 0.207
    assert 2 * 0.05 < fwhm < 2 * 0.2
    coarse = band_width_warning(cfg(5, 10, 0.06))
    assert coarse.startswith("fem.regularisation.D = 0.06") and "under 2 elements" in coarse
    assert band_width_warning(cfg(20, 40, 0.06)) is None
    assert "wider than the specimen" in band_width_warning(cfg(20, 40, 10.0))
    assert band_width_warning(config(tmp_path, reg=None)) is None


def test_the_revs_measured_softening_moduli_set_the_band_warnings(tmp_path):
    """fem.regularisation.softening [steep, mild], the REVs' moduli from their pure DEM tests
    (the regularisation study's 100-disk CN-A/CN-B: 9.4 and 2.1): D 0.06 gives 0.25 at the
    steep one, under two elements of 5 × 10 but not of 10 × 20 (measured: 2 and 3 elements);
    D 0.3 gives 1.19 at the mild one, wider than the specimen (measured: no band from 2 %),
    where the steep one alone (0.56) would not have warned."""
    from femdem_cli.experiments.advice import band_width_warning

    base = config(tmp_path).model_dump(mode="json")

    def cfg(nx, ny, D, softening=(9.4, 2.1)):
        return FemBiaxialConfig.model_validate({
            **base, "mesh": {**base["mesh"], "nx": nx, "ny": ny},
            "fem": {**base["fem"], "regularisation": {
                **REG, "D": D, "r": 1000.0, "softening": list(softening)}}})

    coarse = band_width_warning(cfg(5, 10, 0.06))
    assert "under 2 elements" in coarse and "steep |H| = 9.4" in coarse
    assert band_width_warning(cfg(10, 20, 0.06)) is None
    wide = band_width_warning(cfg(5, 10, 0.3))
    assert "wider than the specimen" in wide and "mild |H| = 2.1" in wide
    assert band_width_warning(cfg(5, 10, 0.3, (9.4, 9.4))) is None
    with pytest.raises(ValueError, match="steep >= mild"):
        cfg(5, 10, 0.06, (2.1, 9.4))
    soft = {"kind": "softening_plasticity", "E": 1000.0, "nu": 0.3, "yield_stress": 2.0,
            "softening_modulus": 40.0, "residual_yield_stress": 1.0}
    with pytest.raises(ValueError, match="gives its own"):      # the law's H is known
        FemBiaxialConfig.model_validate({**cfg(5, 10, 0.06).model_dump(mode="json"),
                                         "material": soft})
