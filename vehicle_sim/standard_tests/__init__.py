"""Standard test manoeuvres and their KPIs: one module per standard (issue 9).

`TESTS` maps every TEST name (`iso7401-step`, ...) to its `StandardTest` (catalogue.py).
"""
from __future__ import annotations

from .catalogue import SIGNALS, Series, StandardTest, TestRun  # noqa: F401

TESTS: dict[str, StandardTest] = {}


def _register(module) -> None:
    for test in module.TESTS:
        TESTS[test.name] = test

# closed-loop and steady-state tests (helper B2)
from . import iso4138  # noqa: E402

_register(iso4138)
from . import iso3888  # noqa: E402

_register(iso3888)
from . import fmvss126  # noqa: E402

_register(fmvss126)
from . import iso17288  # noqa: E402

_register(iso17288)
