"""The root of vehicle_sim's errors, and the errors every part shares.

Every error the package raises for a bad input or a run it cannot finish derives from
`VehicleSimError`; its message is one line (a name or value quoted from a file may hold line
breaks: they are escaped), so an executable prints it as `PROG: error: message` and nothing else.
`exit_code` is the code `vehicle_sim.cli.run` exits with: 2 for bad input or usage (the default),
1 for a run that gave no answer. The classes that also derive from a builtin (ValueError,
RuntimeError) keep it, so code that catches the builtin still catches them.
"""
from __future__ import annotations

EXIT_OK = 0
EXIT_FAILED = 1         # checks failed, or a run gave no answer
EXIT_USAGE = 2          # bad input or usage: nothing was run, or the run could not start
EXIT_INTERRUPTED = 130  # SIGINT, as a shell reports a process killed by it (128 + 2)


def one_line(message: object) -> str:
    """`message` as one line: its line breaks escaped."""
    return str(message).replace('\r', '\\r').replace('\n', '\\n')


class VehicleSimError(Exception):
    """A vehicle_sim error: one-line message, exit code `exit_code` in an executable."""

    exit_code = EXIT_USAGE

    def __init__(self, message: object = '', *args):
        super().__init__(one_line(message), *args)


class UsageError(VehicleSimError):
    """A bad command line: an unknown option, a missing value, options that do not go together."""


class InvalidInput(VehicleSimError, ValueError):
    """A file or value no run can start from; the message names the key or entry and the value."""


class NoResult(VehicleSimError):
    """The run started but gave no answer (no simulator, a run that stopped, a bag left unwritten)."""

    exit_code = EXIT_FAILED
