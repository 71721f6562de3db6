"""Each failure class ends in one line and its exit code: 2 bad usage / config / input, 1 a run
that failed (or the operating system failing it), 3 a bug, with its traceback only under -v."""

from __future__ import annotations

import subprocess
import sys

import h5py
import pytest

from tests.faults.conftest import SMOKE
from tests.faults.helpers import ROOT, env


def one_line(text: str) -> str:
    lines = [ln for ln in text.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, text
    return lines[0]


CONFIGS = {
    "empty": ("", "the config is empty"),
    "duplicate": ("count: 2\ncount: 3\n", ":2: count: duplicate key (first given at line 1)"),
    "nan": ("count: 2\npressure: .nan\n", ":2: pressure: Input should be a finite number"),
    "boolean": ("count: on\n", ":1: count: a boolean (True) is not accepted here"),
    "unknown": ("count: 2\ncuont: 3\n", ":2: cuont: unknown key"),
}


@pytest.mark.parametrize("case", sorted(CONFIGS))
def test_bad_configs_exit_2_in_one_line(cli, tmp_path, case):
    text, message = CONFIGS[case]
    p = tmp_path / "c.yaml"
    p.write_text(text)
    r = cli("generate-revs", p, "--out", tmp_path / "r.h5")
    assert r.exit_code == 2
    line = one_line(r.output)
    assert line.startswith(f"error: {p}") and message in line
    assert not (tmp_path / "r.h5").exists() and not list(tmp_path.glob("*.lock"))


def test_config_that_is_a_folder(cli, tmp_path):
    r = cli("generate-revs", tmp_path, "--out", tmp_path / "r.h5")
    assert r.exit_code == 2 and f"{tmp_path}: cannot read config" in one_line(r.output)


def inputs(tmp_path):
    text = tmp_path / "text.h5"
    text.write_text("not HDF5\n")
    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as f:
        f["x"] = [1, 2]
    folder = tmp_path / "folder.h5"
    folder.mkdir()
    return {"text": (text, "not a readable HDF5 file"),
            "foreign": (foreign, "not a femdem result file"),
            "folder": (folder, "is a folder, not a result file"),
            "missing": (tmp_path / "none.h5", "file not found")}


@pytest.mark.parametrize("case", ["text", "foreign", "folder", "missing"])
def test_bad_input_files_exit_2_in_one_line(cli, tmp_path, case):
    path, message = inputs(tmp_path)[case]
    for args in (["select", path, "--out", tmp_path / "s.h5"],
                 ["plot", path, "--out", tmp_path / "figs"],
                 ["dem-biaxial", SMOKE / "dem_biaxial.yaml", "--revs", path, "--out",
                  tmp_path / "b.h5"]):
        r = cli(*args)
        assert r.exit_code == 2, (args, r.output)
        line = one_line(r.output)
        assert str(path) in line and message in line, (args, line)


@pytest.fixture
def broken_runner(monkeypatch):
    import femdem_cli.experiments.generate as gen

    def set_error(exc):
        def boom(*a, **k):
            raise exc
        monkeypatch.setattr(gen, "run_generate", boom)

    return set_error


def test_a_bug_exits_3_with_the_traceback_only_under_v(cli, tmp_path, broken_runner):
    broken_runner(ZeroDivisionError("division by zero"))
    args = ["generate-revs", SMOKE / "revs.yaml", "--out", tmp_path / "r.h5"]
    r = cli(*args)
    assert r.exit_code == 3
    assert one_line(r.output).startswith("internal error: ZeroDivisionError: division by zero")
    r = cli(*args, "-v")
    assert r.exit_code == 3
    assert "Traceback (most recent call last)" in r.output and "boom" in r.output


def test_the_system_failing_a_run_exits_1_in_one_line(cli, tmp_path, broken_runner):
    broken_runner(OSError(28, "No space left on device"))
    r = cli("generate-revs", SMOKE / "revs.yaml", "--out", tmp_path / "r.h5")
    assert r.exit_code == 1
    assert one_line(r.output) == "run failed: [Errno 28] No space left on device"


@pytest.mark.parametrize("args,message", [
    (["select", "a.h5", "--bogus"], "No such option: --bogus"),
    (["generate-revs"], "Missing argument 'CONFIG'"),
    (["nosuch"], "No such command 'nosuch'"),
    (["generate-revs", "x.yaml", "-j", "two"], "Invalid value for '--workers'"),
])
def test_usage_errors_are_one_line_from_the_entry_point(args, message):
    r = subprocess.run([sys.executable, "-m", "femdem_cli.cli", *args], capture_output=True,
                       text=True, env=env(), cwd=ROOT, timeout=120)
    assert r.returncode == 2
    line = one_line(r.stderr)
    assert line.startswith("error: ") and message.lower() in line.lower(), line
