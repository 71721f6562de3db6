"""benchmarks/mesh_study.py on a toy mesh: it runs through the runner, measures the band the way
``femdem plot`` does, and its two dissipation measures agree (the global one from the load
curve, the law's from κ)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def load():
    spec = importlib.util.spec_from_file_location("mesh_study", ROOT / "benchmarks" / "mesh_study.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_mesh_study_runs_and_measures(tmp_path):
    ms = load()
    fig = tmp_path / "fig.png"
    assert ms.main(["--out", str(tmp_path), "--meshes", "5x10", "--max-strain", "0.006",
                    "--figure", str(fig)]) == 0
    row = json.loads((tmp_path / "summary.json").read_text())["meshes"][0]
    assert row["status"] == "completed" and row["quasi_static"]
    assert row["localised"] and row["through_weak"]
    assert abs(abs(row["inclination_deg"]) - 45.0) < 3.0          # J2 in plane strain: ±45°
    assert row["width"] == pytest.approx(row["width_elements"] * 0.2)
    # both dissipation measures: the global one neglects the band's own elastic energy and
    # the kinetic energy (measured 2-4 % apart on 5 x 10 and 10 x 20)
    assert row["dissipated_global"] == pytest.approx(row["dissipated_law"], rel=0.1)
    assert 0 < row["softening_energy"] < row["dissipated_law"]
    assert fig.stat().st_size > 0 and (tmp_path / "summary.md").read_text().count("\n") == 3


def test_regularisation_goes_under_fem():
    ms = load()
    assert "regularisation" not in ms.config(5, 10, None, 0.01).fem.model_dump()
    from femdem_cli.errors import InputError

    try:
        cfg = ms.config(5, 10, {"kind": "none"}, 0.01)
    except InputError as exc:             # before fem.regularisation exists: the key is named
        assert "fem.regularisation" in str(exc)
    else:
        assert cfg.fem.regularisation.kind == "none"
