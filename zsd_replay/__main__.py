"""``python -m zsd_replay``: the same as the ``zsd-replay`` command."""

from zsd_replay._start import main

main()
