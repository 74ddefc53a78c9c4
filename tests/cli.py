"""Run the ``xar`` command as a user does: a subprocess of this interpreter."""

import subprocess
import sys


def xar(*args, timeout: float = 300) -> subprocess.CompletedProcess:
    """``xar ARGS...``; its exit status, stdout and stderr."""
    return subprocess.run([sys.executable, "-m", "xar_pipeline.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)


def one_line(raised) -> str:
    """The message of ``raised`` (pytest's ``ExceptionInfo``), checked to be what the CLI prints
    as its one line: no newline, no traceback."""
    message = str(raised.value)
    assert "\n" not in message and "Traceback" not in message
    return message
