"""The one runner of vehicle_sim's executables: exit codes, the error line, interrupts.

Every executable's `main` calls `run(prog, body, ...)`; `body` does the work and returns 0 (done)
or 1 (checks failed, or runs without an answer). What it raises becomes one line on stderr,
`PROG: error: message`, and an exit code:

    0    done
    1    checks failed, or a run without an answer (`errors.NoResult`)
    2    bad input or usage: any other `errors.VehicleSimError`, an `OSError` on a file named on
         the command line (unreadable input, unwritable output), a bad command line (`ArgumentParser`)
    130  interrupted (SIGINT) before the end

A broken stdout pipe (`vehicle_sim_bag info BAG | head`) ends the run quietly with 0.
"""
from __future__ import annotations

import argparse
import sys
from typing import Any, Callable, Optional, Union

from .errors import (EXIT_FAILED, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE, UsageError,
                     VehicleSimError, one_line)

__all__ = ['ArgumentParser', 'EXIT_FAILED', 'EXIT_INTERRUPTED', 'EXIT_OK', 'EXIT_USAGE',
           'error', 'os_message', 'run']

Text = Union[str, Callable[[Optional[argparse.Namespace]], str]]


class ArgumentParser(argparse.ArgumentParser):
    """argparse's parser, with a bad command line raised as a UsageError: one line, exit 2, instead
    of the usage text and argparse's own exit (add_subparsers makes its parsers of this class)."""

    def error(self, message):
        raise UsageError(message)


def os_message(exc: OSError) -> str:
    """An OSError as a user reads it: 'FILE: reason' when it names a file, else its first line."""
    if getattr(exc, 'filename', None) and exc.strerror:
        return f'{exc.filename}: {exc.strerror}'
    return (str(exc).splitlines() or [type(exc).__name__])[0]


def error(prog: str, message: object) -> None:
    """The one error line of an executable on stderr."""
    print(f'{prog}: error: {one_line(message)}', file=sys.stderr, flush=True)


def run(prog: Text, body: Callable[[Any], Optional[int]], argv: Any = None, *,
        parser: Optional[argparse.ArgumentParser] = None, interrupted: Text = 'interrupted',
        interrupts: tuple = ()) -> int:
    """An executable's main: `body(parser.parse_args(argv))` (`body(argv)` without a parser),
    its exit code (None: 0), or the code of what it raised (above). `prog`, the name in the
    error line, and `interrupted`, the line printed on SIGINT, may be functions of the parsed
    arguments (None while the command line is parsed). `interrupts` are more exceptions that
    mean SIGINT (rclpy's ExternalShutdownException)."""
    args = None

    def text(t: Text) -> str:
        return t(args) if callable(t) else t

    try:
        if parser is None:
            code = body(argv)
        else:
            args = parser.parse_args(argv)
            code = body(args)
        return EXIT_OK if code is None else code
    except (KeyboardInterrupt, *interrupts):
        print(f'{text(prog)}: {text(interrupted)}', file=sys.stderr, flush=True)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        return EXIT_OK
    except VehicleSimError as exc:
        error(text(prog), exc)
        return exc.exit_code
    except OSError as exc:
        error(text(prog), os_message(exc))
        return EXIT_USAGE
