"""The command's entry point: what must happen before anything heavy is imported.

``record`` takes SIGUSR1 as a snapshot trigger, but its handler is in place only once the
recorder runs, after a second or so of imports; until then the signal's default action
ends the process. A supervisor that triggers a snapshot just after starting the recorder
would kill it. So, for ``record``, the signal is ignored from the first line of our code
on (a trigger before the recorder runs has nothing to keep yet) until the recorder's own
handler replaces it.
"""

from __future__ import annotations

import signal
import sys


def main() -> None:
    """Run the ``zsd-replay`` command (``zsd_replay.cli.main``)."""
    if sys.argv[1:2] == ["record"] and hasattr(signal, "SIGUSR1"):
        signal.signal(signal.SIGUSR1, signal.SIG_IGN)
    from zsd_replay.cli import main as cli_main

    cli_main()
