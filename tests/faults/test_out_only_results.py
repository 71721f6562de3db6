"""``--out`` only ever replaces result files (issue 19, item 6): ``--overwrite`` replaces a
regular file that is a femdem result of the same kind, never a config, a device, a FIFO, a
symbolic link or a foreign file, and every input (configs included) is refused as the output.
Each refusal is exit 2 in one line, and the file refused is byte for byte what it was."""

from __future__ import annotations

import os
import shutil
import stat

import h5py
import pytest

from tests.faults.conftest import SMOKE


def one_line(text: str) -> str:
    lines = [ln for ln in text.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, text
    assert "Traceback" not in text
    return lines[0]


def select(cli, smoke_files, out, *extra):
    return cli("select", smoke_files[0], "--out", out, "--overwrite", *extra)


def dem(cli, smoke_files, out, config=SMOKE / "dem_biaxial.yaml"):
    return cli("dem-biaxial", config, "--revs", smoke_files[1], "--set", "labels=[CN-A]",
               "--out", out, "--overwrite", "-q")


def test_a_fifo_is_never_replaced(cli, tmp_path, smoke_files):
    fifo = tmp_path / "pipe.h5"
    os.mkfifo(fifo)
    for r in (select(cli, smoke_files, fifo), dem(cli, smoke_files, fifo)):
        assert r.exit_code == 2
        assert one_line(r.output) == (f"error: {fifo}: is a FIFO (named pipe), not a result "
                                      "file; --out writes only regular files")
        assert stat.S_ISFIFO(os.lstat(fifo).st_mode)


def test_a_device_is_never_replaced(cli, tmp_path, smoke_files):
    dev = tmp_path / "null"
    try:
        os.mknod(dev, stat.S_IFCHR | 0o600, os.makedev(1, 3))  # what /dev/null is
    except PermissionError:
        pytest.skip("creating a device node needs root")
    r = select(cli, smoke_files, dev)
    assert r.exit_code == 2 and "is a character device, not a result file" in one_line(r.output)
    assert stat.S_ISCHR(os.lstat(dev).st_mode)


@pytest.mark.parametrize("how", ["config", "text", "foreign-hdf5", "other-kind"])
def test_only_a_result_of_the_same_kind_is_replaced(cli, tmp_path, smoke_files, how):
    out = tmp_path / "x.h5"
    if how == "config":
        shutil.copy(SMOKE / "dem_biaxial.yaml", out)
    elif how == "text":
        out.write_text("my notes\n")
    elif how == "foreign-hdf5":
        with h5py.File(out, "w") as f:
            f["data"] = [1.0, 2.0]
    else:
        shutil.copy(smoke_files[0], out)  # a revs result where a dem_biaxial one would go
    before = out.read_bytes()
    r = dem(cli, smoke_files, out)
    assert r.exit_code == 2, r.output
    line = one_line(r.output)
    assert {"config": "not an HDF5 file", "text": "not an HDF5 file",
            "foreign-hdf5": "is an HDF5 file but not a femdem result",
            "other-kind": "is a 'revs' result, not a 'dem_biaxial' one"}[how] in line
    assert out.read_bytes() == before
    assert not list(tmp_path.glob("x.h5.part"))


def test_the_config_itself_is_refused_as_output(cli, tmp_path, smoke_files):
    cfg = tmp_path / "bx.yaml"
    shutil.copy(SMOKE / "dem_biaxial.yaml", cfg)
    before = cfg.read_bytes()
    r = dem(cli, smoke_files, cfg, config=cfg)
    assert r.exit_code == 2
    assert one_line(r.output) == (f"error: {cfg}: is also an input of this command ({cfg}); "
                                  "write the result to another file")
    assert cfg.read_bytes() == before
    gen = tmp_path / "revs.yaml"
    shutil.copy(SMOKE / "revs.yaml", gen)
    before = gen.read_bytes()
    r = cli("generate-revs", gen, "--out", gen, "--overwrite")
    assert r.exit_code == 2 and "is also an input" in one_line(r.output)
    assert gen.read_bytes() == before


def test_a_symbolic_link_is_never_written_through(cli, tmp_path, smoke_files):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    target = elsewhere / "sel.h5"
    assert select(cli, smoke_files, target).exit_code == 0
    before = target.read_bytes()
    link = tmp_path / "link.h5"
    link.symlink_to(target)
    r = select(cli, smoke_files, link)
    assert r.exit_code == 2
    assert one_line(r.output).startswith(f"error: {link}: is a symbolic link (to {target})")
    assert link.is_symlink() and target.read_bytes() == before
    dangling = tmp_path / "dangling.h5"
    dangling.symlink_to(tmp_path / "nowhere.h5")
    r = select(cli, smoke_files, dangling)
    assert r.exit_code == 2 and "is a symbolic link" in one_line(r.output)
    assert not (tmp_path / "nowhere.h5").exists()


def test_a_result_of_the_same_kind_is_replaced(cli, tmp_path, smoke_files):
    out = tmp_path / "sel.h5"
    assert select(cli, smoke_files, out).exit_code == 0
    assert select(cli, smoke_files, out).exit_code == 0
    with h5py.File(out) as f:
        assert f.attrs["kind"] == "selected"
