"""The study's data (no parsing): the checked study file as frozen dataclasses, its limits,
and the one error every part of a study raises. study.py builds these from YAML; sampling,
procedures, execute and output read them.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

from ..errors import InvalidInput

TOP_KEYS = ('base', 'set', 'vary', 'cars', 'samples', 'seed', 'sampling', 'derived', 'speeds_kmh',
            'tests', 'batch_size')
SAMPLINGS = ('random', 'latin_hypercube')
DISTRIBUTIONS = {          # name -> its parameters (all required)
    'uniform': ('low', 'high'),
    'normal': ('mean', 'std'),
    'truncated_normal': ('mean', 'std', 'low', 'high'),
}
MAX_CARS = 10_000_000


class StudyError(InvalidInput):
    """A bad study file; the message is one line naming the entry."""


@dataclass(frozen=True)
class Grid:
    """A grid axis: the values in order (numbers, or strings for a choice parameter)."""
    name: str
    values: tuple


@dataclass(frozen=True)
class Distribution:
    """A random parameter: kind is a DISTRIBUTIONS key, args its parameters by name."""
    name: str
    kind: str
    args: dict


@dataclass(frozen=True)
class TestSpec:
    """One entry of `tests:`: a test name and its options (SI units)."""
    name: str
    options: dict = field(default_factory=dict)

    @property
    def label(self) -> str:
        """How the test column names it: the name, with options where given."""
        if not self.options:
            return self.name
        return self.name + '(' + ', '.join(f'{k}={v:g}' if isinstance(v, float) else f'{k}={v}'
                                           for k, v in sorted(self.options.items())) + ')'


@dataclass(frozen=True)
class Study:
    path: str                          # the study file ('' for a study from a mapping)
    base_files: tuple[str, ...]        # resolved paths
    base: dict                         # flat parameters: base files merged, then `set`
    entries: tuple                     # Grid and Distribution entries in `vary:` order
    cars: tuple[dict, ...]             # explicit cars: {'name': ..., param: value, ...}
    samples: int
    seed: Optional[int]
    sampling: str
    derived: tuple[tuple[str, str], ...]   # (name, expression) in order
    speeds: tuple[float, ...]          # m/s
    tests: tuple[TestSpec, ...]
    batch_size: Optional[int]

    @property
    def grids(self) -> tuple[Grid, ...]:
        return tuple(e for e in self.entries if isinstance(e, Grid))

    @property
    def distributions(self) -> tuple[Distribution, ...]:
        return tuple(e for e in self.entries if isinstance(e, Distribution))

    @property
    def varied(self) -> list[str]:
        """The parameter columns of the table, in file order: grids and distributions in `vary:`
        order, parameters of explicit cars, then derived ones."""
        names: list[str] = []
        for car in self.cars:
            names += [k for k in car if k != 'name' and k not in names]
        names += [e.name for e in self.entries]
        names += [n for n, _ in self.derived]
        return names

    @property
    def n_cars(self) -> int:
        n = max(1, len(self.cars))
        for g in self.grids:
            n *= len(g.values)
        return n * (self.samples if self.distributions else 1)
