"""Shared fixtures: a smoke REV population made once per session (real generation, small).

On a parallel run (pytest-xdist, ``-n`` in pyproject's addopts) the population is made once for
every worker by ``tests/warm_kernels.py``, started beside the workers as soon as one of them has
collected a test that needs it; that compiles numba's kernels once, while the workers run the
tests that need no DEM (ordered first, :data:`DEM_FREE`)."""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(os.path.dirname(__file__), "..", ".numba_cache"))
os.environ.setdefault("MPLBACKEND", "Agg")

import shutil  # noqa: E402
import signal  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

# numba's CPU features set before any test module declares or imports a kernel: a module that
# imported femdem_cli/fem/explicit_kernels first (experiments.fem_biaxial does) would give this
# process other settings than the commands', and a second set of compiled DEM kernels
import femdem_cli.dem  # noqa: E402,F401

ROOT = Path(__file__).resolve().parents[1]
SHARED = "FEMDEM_TEST_SHARED"    # the folder of the warm-up (set by the xdist controller)
# tests that run no DEM kernel unless they ask for the smoke REVs, by path or node id prefix (a
# hint for the order of a parallel run: they keep the workers busy while the kernels compile;
# nothing else depends on it)
DEM_FREE = ("tests/fem/", "tests/plots/", "tests/test_config.py", "tests/test_status.py",
            "tests/test_resume_key.py", "tests/faults/test_exit_codes.py",
            "tests/faults/test_non_regular_inputs.py",
            "tests/faults/test_full_disk.py::test_fem_biaxial_on_a_disk",   # fe_elastic runs
            "tests/faults/test_signals_any_moment.py::test_a_s",
            "tests/faults/test_signals_any_moment.py::test_a_one_millisecond_storm_from_the_start[fem")
# the tests of more than ~8 s on a quiet 2-core run (CI's --durations), sent first within their
# part (DEM-free, then the rest): a long one sent last runs alone at the end, the other worker idle
LONG = ("tests/faults/test_signals_any_moment.py::test_a_storm",
        "tests/faults/test_signals_any_moment.py::test_a_one_millisecond",
        "tests/faults/test_full_disk.py::test_fem_biaxial_on_a_disk",
        "tests/faults/test_sweep_overwrite_kill.py",
        "tests/coupling/test_dask_cluster.py",
        "tests/coupling/test_advice.py::test_min_iterations_warning_on_real_runs",
        "tests/test_cli.py::test_demo_runs_the_pipeline_at_toy_size",
        "tests/coupling/test_fem_dem_runs.py::test_kill_and_resume_equals_uninterrupted",
        "tests/faults/test_hostile_data.py",
        "tests/faults/test_cluster_faults.py::test_a_scheduler_killed",
        "tests/faults/test_cluster_faults.py::test_losing_every_worker",
        "tests/test_bench.py")   # one xdist group: its setup runs the real bench
WARM_WAIT_S = 1800.0             # a warm-up that never says ready or failed: make them here
_warm: list[subprocess.Popen] = []   # the controller's warm-up process


def _controller(config) -> bool:
    return getattr(config, "workerinput", None) is None and bool(
        config.pluginmanager.hasplugin("xdist") and config.getoption("numprocesses", None))


def pytest_configure(config):
    if _controller(config):
        os.environ[SHARED] = tempfile.mkdtemp(prefix="femdem-tests-")  # the workers inherit it


def _needs_smoke(item) -> bool:
    return bool({"smoke_files", "warm_kernels"} & set(getattr(item, "fixturenames", ())))


def pytest_collection_modifyitems(config, items):
    shared = os.environ.get(SHARED)
    if getattr(config, "workerinput", None) is None or not shared:
        return
    if any(_needs_smoke(i) for i in items):
        Path(shared, "wanted").touch()
    rel = lambda i: Path(str(i.path)).resolve().relative_to(ROOT).as_posix()  # noqa: E731

    def rank(i) -> tuple[bool, bool]:
        node = rel(i) + "::" + i.name
        return not (node.startswith(DEM_FREE) and not _needs_smoke(i)), not node.startswith(LONG)

    items.sort(key=rank)   # stable: the collection's order within each part


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_node_collection_finished(node, ids):
    # the controller, before it schedules any test: start the warm-up once, if a worker wants it
    shared = Path(os.environ[SHARED])
    if (shared / "wanted").exists() and not (shared / "started").exists():
        with (shared / "warm.log").open("w") as log:
            _warm.append(subprocess.Popen([sys.executable, "-m", "tests.warm_kernels",
                                           str(shared)], cwd=ROOT, stdout=log,
                                          stderr=subprocess.STDOUT, start_new_session=True))
        (shared / "started").touch()


def pytest_terminal_summary(terminalreporter, config):
    # a failed warm-up costs only time (each worker then makes the REVs itself): say why
    failed = Path(os.environ.get(SHARED, "/nonexistent"), "failed")
    if _controller(config) and failed.exists():
        terminalreporter.write_line("tests/warm_kernels.py failed (the workers made the smoke "
                                    "REVs themselves):\n" + failed.read_text(), yellow=True)


def pytest_unconfigure(config):
    if _controller(config):
        for warm in _warm:
            if warm.poll() is None:   # an interrupted run, or one that needed little
                os.killpg(warm.pid, signal.SIGKILL)   # its explicit half too
            warm.wait()
        shutil.rmtree(os.environ.pop(SHARED), ignore_errors=True)


def _warmed_smoke() -> tuple[Path, Path] | None:
    """The warm-up's smoke REVs, once ready; None where there is none (or it failed)."""
    shared = os.environ.get(SHARED)
    if not shared or not Path(shared, "started").exists():
        return None
    d = Path(shared)
    end = time.monotonic() + WARM_WAIT_S
    while not (d / "ready").exists():
        if (d / "failed").exists() or time.monotonic() > end:
            return None       # made here instead: a failure shows in the test that needs them
        time.sleep(0.2)
    return d / "revs.h5", d / "selected.h5"


@pytest.fixture(scope="session")
def smoke_files(tmp_path_factory):
    """(revs.h5, selected.h5) of configs/smoke/revs.yaml (read only: shared by the workers)."""
    from tests.warm_kernels import make_smoke

    return _warmed_smoke() or make_smoke(tmp_path_factory.mktemp("smoke"))


@pytest.fixture(scope="session")
def warm_kernels() -> None:
    """For a test that runs the DEM kernels without the smoke REVs (the demo, the bench): on a
    parallel run, the warm-up's kernels compiled first (not compiled a second time beside it)."""
    _warmed_smoke()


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
