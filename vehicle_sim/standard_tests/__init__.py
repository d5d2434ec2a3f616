"""Standard test manoeuvres and their KPIs: one module per standard (issue 9).

`TESTS` maps every TEST name (`iso7401-step`, ...) to its `StandardTest` (catalogue.py).
"""
from __future__ import annotations

from .catalogue import SIGNALS, Series, StandardTest, TestRun  # noqa: F401

TESTS: dict[str, StandardTest] = {}


def _register(module) -> None:
    for test in module.TESTS:
        TESTS[test.name] = test


from . import fmvss126, iso3888, iso4138, iso7401, iso13674, iso17288  # noqa: E402

for _module in (iso4138, iso7401, iso13674, iso17288, fmvss126, iso3888):
    _register(_module)
