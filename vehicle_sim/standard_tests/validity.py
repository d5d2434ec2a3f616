"""Whether a run answered its test's question: one vocabulary for every run (no ROS).

An engineer reads a KPI table at face value, so a run that could not answer carries no KPI:

answered (the KPIs stand):
  ok                  the test ran as specified
  spun                the car spun (a valid result of a limit test: its KPIs say so)
  failed gate         the car did not pass a gate or limit of the test (ISO 3888 cones, FMVSS 126
                      ratios): a result, not a fault
no answer (every KPI is None; `message` says why, with numbers):
  diverged            the model left its range (a state passed its hold, a NaN)
  unstable            the car is above its critical speed or flutters in free control
  target_not_reached  the car cannot reach the test's target (lateral acceleration, radius,
                      speed): the message gives the best it reaches
  input_limited       the input the test prescribes could not be applied (steering lock,
                      torque limit)
  invalid             the record does not meet the test's conditions (not steady, too short)
  failed              the procedure could not be carried out (the message says why)

Every procedure of the catalogue is wrapped by `judged` (standard_tests/__init__.py), so the CLI,
the sweeps and the pytest kit all see the same status; the model's status bits, or-ed over the
run (Series.status), decide diverged and unstable after the KPIs are computed.
"""
from __future__ import annotations

import functools
from typing import TYPE_CHECKING, Callable, Iterable, Optional

import numpy as np

from .. import model
from ..errors import NoResult
from .kpis import KpiError

if TYPE_CHECKING:                  # catalogue imports nothing of this module, but judged()
    from .catalogue import TestRun  # imports TestRun late: keep the module import order

OK, SPUN, FAILED_GATE = 'ok', 'spun', 'failed gate'
DIVERGED, UNSTABLE, TARGET_NOT_REACHED = 'diverged', 'unstable', 'target_not_reached'
INPUT_LIMITED, INVALID, FAILED = 'input_limited', 'invalid', 'failed'
ANSWERED = (OK, SPUN, FAILED_GATE)
NO_ANSWER = (DIVERGED, UNSTABLE, TARGET_NOT_REACHED, INPUT_LIMITED, INVALID, FAILED)
STATUSES = ANSWERED + NO_ANSWER


class NoAnswer(NoResult, ValueError):
    """Raised by a procedure that cannot answer: `status` one of NO_ANSWER, a one-line message.
    `run` (optional): identifying values of the run (TestRun.run), `kpis`: the KPI names."""

    def __init__(self, status: str, message: str, run: Optional[dict] = None,
                 kpis: tuple = ()):
        if status not in NO_ANSWER:
            raise ValueError(f'{status!r} is not a no-answer status ({", ".join(NO_ANSWER)})')
        super().__init__(message)
        self.status, self.message = status, message
        self.run, self.kpis = dict(run or {}), tuple(kpis)


def answered(status: str) -> bool:
    return status in ANSWERED


def model_verdict(bits: int) -> Optional[tuple[str, str]]:
    """(status, message) where the model's status bits (or-ed over a run) say the run has no
    answer, else None."""
    if bits & model.STATUS_DIVERGED:
        cause = ('; the car ran above its critical speed (oversteer: 1 + K v^2 <= 0, 5.42)'
                 if bits & model.STATUS_ABOVE_CRITICAL_SPEED else '')
        return DIVERGED, ('the model left its range (a state reached its hold: sideslip or yaw '
                          f'rate beyond what any car reaches){cause}; no KPI of this run is '
                          'physical')
    if bits & model.STATUS_ABOVE_CRITICAL_SPEED:
        return UNSTABLE, 'the car ran above its critical speed (oversteer: 1 + K v^2 <= 0, 5.42)'
    if bits & model.STATUS_FREE_CONTROL_UNSTABLE:
        return UNSTABLE, 'the released steering wheel flutters (free control unstable)'
    return None


def model_notes(bits: int, linear_tyres: bool = True) -> list[str]:
    """What the model's status bits say of an answered run (kept in its message). Beyond the
    linear range matters for linear tyres only: a Magic Formula car is modelled there."""
    out = []
    if linear_tyres and bits & model.STATUS_BEYOND_LINEAR_RANGE:
        out.append(f'beyond the linear range (|ay| > {model.LINEAR_RANGE_LAT_ACC:g} m/s^2 '
                   'during the run)')
    if bits & model.STATUS_SPINNING:
        out.append('the car spun (|sideslip| beyond the spin threshold)')
    if bits & model.STATUS_WHEEL_LIFT:
        out.append('a wheel lifted off')
    return out


def bits_of(status) -> int:
    """The model status bits or-ed over a sequence of samples (0 where there is none)."""
    if status is None or len(status) == 0:
        return 0
    return int(np.bitwise_or.reduce(np.asarray(status).astype(np.int64)))


def series_bits(series) -> int:
    """The model status bits or-ed over a series (0 where the series has none)."""
    return bits_of(getattr(series, 'status', None))


def model_status(bits: int, linear_tyres: bool = True) -> tuple[str, str]:
    """(status, message) of a run judged by its model bits alone: the verdict where they say
    it has no answer, else 'ok' with what the model flagged."""
    verdict = model_verdict(bits)
    if verdict is not None:
        return verdict
    return OK, '; '.join(model_notes(bits, linear_tyres))


def void(kpis: Iterable[str]) -> dict:
    """The KPIs of a run without an answer: every name kept, every value None."""
    return {k: None for k in kpis}


def judge(run: TestRun, linear_tyres: bool = True) -> TestRun:
    """Set run.status and run.message from the model's bits in its series and its KPIs'
    own verdicts ('spun', 'passed'): a run the model flags as diverged or unstable loses its
    KPIs. Runs already without an answer are left as they are."""
    if run.status in NO_ANSWER:
        run.kpis = void(run.kpis)
        return run
    bits = series_bits(run.series) | int(run.extra.get('status_bits', 0))
    verdict = model_verdict(bits)
    if verdict is not None:
        run.status, run.message = verdict
        run.kpis = void(run.kpis)
        return run
    notes = model_notes(bits, linear_tyres)
    if run.status == OK:
        if run.kpis.get('spun') is True:
            run.status = SPUN
        elif run.kpis.get('passed') is False:
            run.status = FAILED_GATE
            notes.insert(0, gate_message(run.kpis, run.extra.get('evaluation') or {}))
    if notes:
        run.message = '; '.join(([run.message] if run.message else []) + notes)
    return run


def gate_message(kpis: dict, limits: dict) -> str:
    """Which gate or limit a run missed, with its numbers: the failed `*_passed` lanes and
    the smallest clearance (ISO 3888), the FMVSS 126 ratios and displacement beyond their
    limits (`limits`: the run's evaluation options, where the limits are)."""
    out = [f"{k[:-len('_passed')].replace('_', ' ')} not passed" for k, v in kpis.items()
           if k.endswith('_passed') and k != 'passed' and v is False]
    if kpis.get('minimum_clearance') is not None and out:
        out.append(f"minimum clearance {kpis['minimum_clearance']:.3f} m")
    for key, text in (('yaw_rate_ratio_1s', 'yaw rate ratio at COS + 1 s'),
                      ('yaw_rate_ratio_1_75s', 'yaw rate ratio at COS + 1.75 s')):
        value, limit = kpis.get(key), limits.get(f'{key}_limit')
        if value is not None and limit is not None and abs(value) > limit:
            out.append(f'{text} |{value:.3f}| > {limit:g}')
    y, y_min = kpis.get('lateral_displacement'), limits.get('displacement_limit')
    amplitude, sis = kpis.get('steering_wheel_angle_amplitude'), limits.get('sis_amplitude')
    factor = limits.get('responsiveness_factor')
    if y is not None and y_min is not None and amplitude is not None and sis is not None \
            and factor is not None and amplitude >= factor * sis * 0.999 and y < y_min:
        out.append(f'lateral displacement {y:.3f} m < {y_min:g} m')
    return 'failed: ' + ('; '.join(out) if out else 'passed is false')


def judged(test_name: str, simulate: Callable) -> Callable:
    """A test's simulate(params, direction, **options) whose runs all carry a status: NoAnswer
    from the procedure becomes one run without KPIs; every other run is judged."""
    from .catalogue import TestRun
    from .kpi_names import KPI_NAMES
    names = KPI_NAMES.get(test_name, ())

    @functools.wraps(simulate)
    def run(params, direction, **overrides):
        try:
            made = simulate(params, direction, **overrides)
        except NoAnswer as exc:
            return [TestRun(test_name, '', direction, {'speed': overrides.get('speed'),
                                                       **exc.run},
                            void(exc.kpis or names), None, {}, exc.status, exc.message)]
        except KpiError as exc:          # the run happened, its record gives no KPI
            return [TestRun(test_name, '', direction, {'speed': overrides.get('speed')},
                            void(names), None, {}, FAILED, f'no KPI from the run: {exc}')]
        linear = params.tyres.model == 'linear'
        return [judge(r, linear) for r in made]
    return run
