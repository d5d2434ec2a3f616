"""Standard test manoeuvres and their KPIs: one module per standard (issue 9).

`TESTS` maps every TEST name (`iso7401-step`, ...) to its `StandardTest` (catalogue.py).
"""
from __future__ import annotations

from .catalogue import SIGNALS, Series, StandardTest, TestRun  # noqa: F401

TESTS: dict[str, StandardTest] = {}


def _register(module) -> None:
    for test in module.TESTS:
        TESTS[test.name] = test


# open-loop ISO 7401 and the ISO 13674-1 weave (helper B1)
from . import iso7401, iso13674  # noqa: E402

_register(iso7401)
_register(iso13674)
