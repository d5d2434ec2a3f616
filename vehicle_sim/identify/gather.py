"""The simulations of several fits gathered into one batch call per record (no ROS).

The restarts of a fit run side by side, one thread each; every time each of them needs its cars
simulated (the trial point and its perturbations), `Gatherer.run` waits until every fit still
running has asked, then simulates all their cars of one record and one input table in one
model.run_batch_outputs call and hands each fit its own results. A batch block holds 64 cars and
costs the same however many of them are used, so the restarts cost about as much as one fit.
A batch equals its single runs bit for bit: a fit's numbers do not depend on what it was
gathered with.
"""
from __future__ import annotations

import threading
from typing import Hashable, Sequence

from .experiment import Experiment, InputShift, Simulated

Job = tuple[int, InputShift, list]          # (record index, input table, packed cars)


class Gatherer:
    """`run(jobs)` from each of `members` threads (`leave()` once a thread is done); `rounds`
    counts the batch rounds, `progress(rounds)` is called after each."""

    def __init__(self, experiments: Sequence[Experiment], members: int, progress=None):
        self.experiments = experiments
        self.active = members
        self.cv = threading.Condition()
        self.pending: dict[Hashable, list[Job]] = {}
        self.results: dict[Hashable, list[list[Simulated]] | BaseException] = {}
        self.generation = 0
        self.rounds = 0
        self.progress = progress

    def run(self, jobs: list[Job]) -> list[list[Simulated]]:
        """The results of `jobs` (per job, per car), once every active member has asked."""
        me = threading.get_ident()
        with self.cv:
            self.pending[me] = jobs
            if len(self.pending) >= self.active:
                self._execute()
            else:
                generation = self.generation
                while generation == self.generation:
                    self.cv.wait()
            result = self.results.pop(me)
        if isinstance(result, BaseException):
            raise result
        return result

    def leave(self) -> None:
        with self.cv:
            self.active -= 1
            if self.pending and len(self.pending) >= self.active:
                self._execute()

    def _execute(self) -> None:
        """Simulate every pending job (the lock held): one call per record and input table."""
        try:
            groups: dict[tuple[int, InputShift], list] = {}
            for member, jobs in self.pending.items():
                for n, (e, shift, cars) in enumerate(jobs):
                    groups.setdefault((e, shift), []).append((member, n, cars))
            out: dict[Hashable, list] = {m: [None] * len(jobs) for m, jobs in self.pending.items()}
            for (e, shift), parts in groups.items():
                cars = [P for _, _, c in parts for P in c]
                sims = self.experiments[e].simulate(cars, shift)
                i = 0
                for member, n, c in parts:
                    out[member][n] = sims[i:i + len(c)]
                    i += len(c)
            self.results.update(out)
        except BaseException as exc:      # every waiting fit sees it, none waits forever
            self.results.update({m: exc for m in self.pending})
        self.pending = {}
        self.generation += 1
        self.rounds += 1
        self.cv.notify_all()
        if self.progress is not None:
            self.progress(self.rounds)
