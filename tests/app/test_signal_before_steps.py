"""SIGTERM or SIGINT while ``lmesim run`` reads and prepares its case: exit 130 at once, nothing written (issue 15 B.7).

The CLI's handler raised KeyboardInterrupt wherever Python was. While numba loads its
kernels that can be inside a ctypes callback, which swallows the exception or hands it
back to C: SIGTERM 1.4-3.2 s into ``lmesim run examples/taylor_bar.toml`` gave, in 50
tries, one segfault (exit -11), one SystemError (exit 1) and one run that ignored the
signal and completed (exit 0). The handler now writes one line and exits 130 without
raising. The test sends the signal from inside a ctypes callback during prepare, where
the old handler's KeyboardInterrupt was swallowed and the run completed (exit 0).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import pytest

from tests.plate_case import plate_case

CHILD = """
import ctypes, os, signal, sys
from lmesim.app import cli, runner

real = runner.prepare
SIG = getattr(signal, sys.argv[3])


def prepare(case, build_basis=True):
    def callback():  # as numba's object-cache hooks are called by LLVM
        os.kill(os.getpid(), SIG)
        total = 0
        for i in range(100000):  # the Python handler runs here, inside the callback
            total += i
        return 1

    ctypes.CFUNCTYPE(ctypes.c_int)(callback)()
    return real(case, build_basis)


runner.prepare = prepare
sys.exit(cli.main(["run", sys.argv[1], "--out", sys.argv[2], "--no-progress"]))
"""


@pytest.mark.parametrize("sig", ["SIGTERM", "SIGINT"])
def test_a_signal_inside_a_callback_while_preparing_exits_130_and_writes_nothing(tmp_path, sig):
    case = tmp_path / "plate.toml"
    case.write_text(plate_case())
    out = tmp_path / "run"
    env = {k: v for k, v in os.environ.items() if k != "LMESIM_KERNELS"}
    proc = subprocess.run([sys.executable, "-c", CHILD, str(case), str(out), sig], env=env, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 130, (proc.returncode, proc.stderr)
    assert proc.stderr.strip().splitlines()[-1] == (f"lmesim: interrupted by {sig} before the steps: no run "
                                                    "directory was written")
    assert "Traceback" not in proc.stderr
    assert not out.exists()


def test_the_handlers_are_restored_after_main(tmp_path):
    from lmesim.app.cli import main

    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    case = tmp_path / "plate.toml"
    case.write_text(plate_case())
    assert main(["check", str(case)]) == 0
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before
