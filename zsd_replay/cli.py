"""The ``zsd-replay`` command line: each command parses its arguments and calls the library."""

from __future__ import annotations

import sys
from collections.abc import Callable
from functools import wraps
from typing import Any, TypeVar

import click

from zsd_replay import __version__
from zsd_replay.errors import ZsdError

__all__ = ["main"]

F = TypeVar("F", bound=Callable[..., Any])


def handle_errors(func: F) -> F:
    """Turn a ``ZsdError`` into one line on stderr and exit code 1."""

    @wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except ZsdError as err:
            click.echo(f"zsd-replay: error: {err}", err=True)
            sys.exit(1)

    return wrapper  # type: ignore[return-value]


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="zsd-replay")
def main() -> None:
    """Record, replay and inspect camera + CAN logs for the zero-speed detector."""
