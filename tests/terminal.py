"""Run the CLI with its stderr on a terminal (a pseudo-terminal), as a person at a desk does."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys


def on_terminal(*args: str, timeout: float = 300) -> tuple[int, bytes]:
    """``zsd-replay ARGS`` with stderr on a pty and CI unset (it turns progress off)."""
    main_fd, term = os.openpty()
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "zsd_replay", *args],
            stderr=term, stdout=subprocess.PIPE, env=env, timeout=timeout, check=False,
        )  # fmt: skip
    finally:
        os.close(term)
    said = b""
    with contextlib.suppress(OSError):  # EIO once the terminal's other end is closed
        while chunk := os.read(main_fd, 4096):
            said += chunk
    os.close(main_fd)
    return proc.returncode, said
