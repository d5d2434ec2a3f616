"""Standard test manoeuvres and their KPIs: one module per standard.

`TESTS` maps every TEST name (`iso7401-step`, ...) to its `StandardTest` (catalogue.py), whose
`simulate` is wrapped so that every run it returns carries a validity status (validity.py).
"""
from __future__ import annotations

import dataclasses

from .catalogue import SIGNALS, Series, StandardTest, TestRun  # noqa: F401
from .validity import judged

TESTS: dict[str, StandardTest] = {}


def _register(module) -> None:
    for test in module.TESTS:
        TESTS[test.name] = dataclasses.replace(test, simulate=judged(test.name, test.simulate))


from . import (fmvss126, iso3888, iso4138, iso7401, iso7975, iso9816, iso13674,  # noqa: E402
               iso17288, iso21994)

for _module in (iso4138, iso7401, iso13674, iso17288, fmvss126, iso3888, iso21994, iso7975,
                iso9816):
    _register(_module)
