"""A function run in a forked child process: how ``osor up`` starts the simulated hand and the
driver's own process.

A child forked before ROS starts begins with everything ``osor up`` has already imported and
loaded, where a fresh interpreter would spend most of its start (about half a second of CPU in each
of the two) importing the same modules again. Nothing is shared after the fork: the child has its
own copy of the interpreter, keeps only its standard streams open (as ``subprocess`` closes the
other descriptors), and ends with ``os._exit``, so nothing of the parent's (atexit handlers,
buffered output, finalisers) runs twice.
"""

from __future__ import annotations

import contextlib
import gc
import os
import signal
import subprocess
import sys
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import IO, NoReturn

#: How often ``wait(timeout)`` looks whether the child has ended.
_POLL_S = 0.01


class ForkedProcess:
    """``target()`` in a forked child named ``name`` (what ``ps -o comm`` and ``top`` show), in a
    process group of its own; the status it returns is the child's exit status, an exception's is 1
    with its traceback on stderr. With ``stdin_pipe`` the child reads its stdin from ``self.stdin``;
    with ``stdout_pipe`` its stdout comes out of ``self.stdout``.

    The parent's side is the part of ``subprocess.Popen`` that ``osor up`` uses."""

    def __init__(
        self, target: Callable[[], int], name: str, *, stdin_pipe: bool = False, stdout_pipe: bool = False
    ) -> None:
        stdin_read, stdin_write = os.pipe() if stdin_pipe else (None, None)
        stdout_read, stdout_write = os.pipe() if stdout_pipe else (None, None)
        sys.stdout.flush()  # else the child would write the parent's buffered output a second time
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:
            _run_child(target, name, stdin_read, stdout_write)
        with contextlib.suppress(OSError):  # the child does the same; whichever runs first
            os.setpgid(pid, pid)
        self.pid = pid
        self.returncode: int | None = None
        self.stdin: IO[str] | None = None
        self.stdout: IO[str] | None = None
        if stdin_pipe:
            os.close(stdin_read)
            self.stdin = open(stdin_write, "w")  # noqa: SIM115 (closed by its user, as Popen's)
        if stdout_pipe:
            os.close(stdout_write)
            self.stdout = open(stdout_read)  # noqa: SIM115

    def poll(self) -> int | None:
        """The exit status once the child has ended (it is then reaped), else None."""
        if self.returncode is None:
            pid, status = os.waitpid(self.pid, os.WNOHANG)
            if pid:
                self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        """The exit status, once the child has ended; subprocess.TimeoutExpired after ``timeout`` s."""
        if timeout is None:
            while self.returncode is None:
                self.returncode = os.waitstatus_to_exitcode(os.waitpid(self.pid, 0)[1])
            return self.returncode
        deadline = time.monotonic() + timeout
        while (status := self.poll()) is None:
            if time.monotonic() >= deadline:
                raise subprocess.TimeoutExpired(f"pid {self.pid}", timeout)
            time.sleep(_POLL_S)
        return status

    def send_signal(self, signum: int) -> None:
        if self.poll() is None:  # a reaped child's pid may already be another process's
            os.kill(self.pid, signum)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


def _run_child(target: Callable[[], int], name: str, stdin: int | None, stdout: int | None) -> NoReturn:
    status = 1
    try:
        os.setpgid(0, 0)
        # As a fresh interpreter starts; the target installs its own handlers.
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        for standard, fd in ((0, stdin), (1, stdout)):
            if fd is not None:
                os.dup2(fd, standard)
        _standard_streams()
        os.closerange(3, os.sysconf("SC_OPEN_MAX"))  # the parent's locks and pipes stay the parent's
        with contextlib.suppress(OSError):
            Path("/proc/self/comm").write_text(name)
        # What the child inherited is never garbage: the collector's passes skip it, and the pages
        # it lies on stay shared with the parent.
        gc.freeze()
        status = target()
    except SystemExit as exit_request:
        status = exit_request.code if isinstance(exit_request.code, int) else int(exit_request.code is not None)
    except BaseException:
        traceback.print_exc()
    finally:
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        os._exit(status)


def _standard_streams() -> None:
    """``sys.stdin``, ``stdout`` and ``stderr`` on descriptors 0, 1 and 2, as in a fresh interpreter:
    a parent that had redirected them elsewhere (a test's capture, an embedding application) would
    otherwise leave its child writing to descriptors the child has closed."""
    for fd, name, mode in ((0, "stdin", "r"), (1, "stdout", "w"), (2, "stderr", "w")):
        try:
            standard = getattr(sys, name).fileno() == fd
        except (AttributeError, OSError, ValueError):  # io.UnsupportedOperation is an OSError
            standard = False
        if not standard:
            setattr(sys, name, open(fd, mode, buffering=1 if mode == "w" else -1, closefd=False))  # noqa: SIM115
