"""The forked children of ``osor up`` (osor_cli.forked): their status, streams, name, process group
and descriptors."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from osor_cli.forked import ForkedProcess


def test_the_target_s_status_is_the_exit_status_and_an_exception_s_is_one_with_its_traceback(capfd):
    assert ForkedProcess(lambda: 3, "osor-test").wait(timeout=10) == 3
    assert ForkedProcess(lambda: sys.exit(4), "osor-test").wait(timeout=10) == 4

    def fail() -> int:
        raise ValueError("a bug in the child")

    assert ForkedProcess(fail, "osor-test").wait(timeout=10) == 1
    assert "ValueError: a bug in the child" in capfd.readouterr().err


def test_the_child_reads_its_stdin_pipe_and_writes_its_stdout_pipe():
    def echo() -> int:
        print(f"got {sys.stdin.readline().strip()}", flush=True)
        return 0

    child = ForkedProcess(echo, "osor-test", stdin_pipe=True, stdout_pipe=True)
    child.stdin.write("/dev/pts/7\n")
    child.stdin.close()
    assert child.stdout.readline() == "got /dev/pts/7\n"
    assert child.wait(timeout=10) == 0
    child.stdout.close()


def test_the_child_has_its_name_its_own_process_group_and_none_of_the_parent_s_descriptors(tmp_path):
    held = open(tmp_path / "held", "w")  # noqa: SIM115 (a descriptor the parent holds, as a lock file)

    def check() -> int:
        with open("/proc/self/comm") as name:
            assert name.read().strip() == "osor-test"
        assert os.getpgid(0) == os.getpid()
        try:
            os.fstat(held.fileno())
        except OSError:
            return 0
        return 5  # the parent's descriptor is still open here

    try:
        assert ForkedProcess(check, "osor-test").wait(timeout=10) == 0
    finally:
        held.close()


def test_a_child_is_signalled_polled_and_waited_for_with_a_timeout():
    child = ForkedProcess(lambda: time.sleep(60) or 0, "osor-test")
    assert child.poll() is None
    with pytest.raises(subprocess.TimeoutExpired):
        child.wait(timeout=0.05)
    child.send_signal(signal.SIGTERM)
    assert child.wait(timeout=10) == -signal.SIGTERM
    child.kill()  # an ended child is not signalled: its pid may be another process's by now
    assert child.poll() == -signal.SIGTERM
