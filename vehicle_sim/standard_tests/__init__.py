"""Standard test manoeuvres and their KPIs: one module per standard (issue 9).

`TESTS` maps every TEST name (`iso7401-step`, ...) to its `StandardTest` (catalogue.py).
"""
from __future__ import annotations

from .catalogue import SIGNALS, Series, StandardTest, TestRun  # noqa: F401

TESTS: dict[str, StandardTest] = {}


def _register(module) -> None:
    for test in module.TESTS:
        TESTS[test.name] = test


# steady-state, free-control, sine-with-dwell and closed-loop lane-change tests (helper B2)
from . import fmvss126, iso3888, iso4138, iso17288  # noqa: E402

_register(iso4138)
_register(iso17288)
_register(fmvss126)
_register(iso3888)
