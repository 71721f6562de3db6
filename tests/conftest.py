"""Shared fixtures: a smoke REV population made once per session (real generation, small)."""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(os.path.dirname(__file__), "..", ".numba_cache"))
os.environ.setdefault("MPLBACKEND", "Agg")

from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def smoke_files(tmp_path_factory):
    """(revs.h5, selected.h5) of configs/smoke/revs.yaml."""
    from femdem_cli.config.base import load_config
    from femdem_cli.config.revs import GenerateConfig
    from femdem_cli.experiments.generate import run_generate
    from femdem_cli.experiments.select import run_select

    d = tmp_path_factory.mktemp("smoke")
    cfg = load_config(ROOT / "configs/smoke/revs.yaml", GenerateConfig)
    run_generate(cfg, d / "revs.h5")
    run_select(d / "revs.h5", d / "selected.h5")
    return d / "revs.h5", d / "selected.h5"


@pytest.fixture
def cli():
    """Invoke the femdem app in-process; returns the click Result."""
    from typer.testing import CliRunner

    import femdem_cli.cli  # noqa: F401  (registers every subcommand)
    from femdem_cli.commands.common import app

    runner = CliRunner()

    def invoke(*args):
        return runner.invoke(app, [str(a) for a in args])

    return invoke
