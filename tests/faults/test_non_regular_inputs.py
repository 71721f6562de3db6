"""Non-regular input files are refused (issue 19, item 8, in part): a FIFO given as ``--revs``
(or as a config, or to ``plot``) used to block the open for ever; now it is exit 2 in one line
at once (``io/inputs.check_input_file``, called by ``open_result`` and ``read_yaml``)."""

from __future__ import annotations

import os
import signal
import stat
import subprocess

import pytest

from tests.faults.conftest import SMOKE
from tests.faults.helpers import femdem, one_line


@pytest.fixture
def fifo(tmp_path):
    p = tmp_path / "revs.h5"
    os.mkfifo(p)
    return p


@pytest.mark.parametrize("args,what", [
    (("dem-biaxial", SMOKE / "dem_biaxial.yaml", "--revs", "{fifo}"), "a result file"),
    (("fem-biaxial", SMOKE / "fem_homogeneous.yaml", "--revs", "{fifo}"), "a result file"),
    (("select", "{fifo}"), "a result file"),
    (("plot", "{fifo}"), "a result file"),
    (("show-config", "{fifo}"), "a config file"),
    (("sweep", "{fifo}"), "a config file"),
])
def test_a_fifo_input_is_refused_at_once(tmp_path, fifo, args, what):
    args = [str(a).replace("{fifo}", str(fifo)) for a in args] + ["--out", str(tmp_path / "o/")]
    if args[0] == "show-config":
        args = args[:2]
    # a child process: a blocked open would hang the test runner itself
    p = femdem(*args)
    try:
        _, err = p.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        p.communicate()
        pytest.fail(f"{args[0]} blocked on the FIFO for 60 s")
    assert p.returncode == 2, err
    assert one_line(err) == (f"error: {fifo}: is a FIFO (named pipe), not {what}; give a "
                                  "regular file")
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert not (tmp_path / "o").exists() or not list((tmp_path / "o").iterdir())
