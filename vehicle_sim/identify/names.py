"""What a fit may vary: the names of `--fit`, each with its bounds and the scale the fit works in.

Three kinds of name:

* a car parameter of the schema (params.SCHEMA): a number of the vehicle, tyres, steering or
  road group, bounded by its documented range (low, high);
* `offset.SIGNAL`: a constant offset of a measured signal (measured = true + offset), of an
  input (the steering-wheel angle or torque, the speed) or of a fitted output;
* `delay.SIGNAL`: a measurement delay of a signal (measured(t) = true(t - delay)), s, within
  +-MAX_DELAY.

The fit varies theta = value / scale (scale: |base value|, or a signal's typical size for an
offset whose base is 0), so that every unknown is of order one for the trust region and the
finite differences.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import InvalidInput
from ..params import SPECS, Params

OFFSET, DELAY, PARAMETER = 'offset', 'delay', 'parameter'
CAR_GROUPS = ('vehicle', 'tyres', 'steering', 'road')
MAX_DELAY = 0.5                 # s: a sensor or bus latency, never a time shift of the record
DELAY_SCALE = 0.01              # s: one sample of 100 Hz data
# the typical size of each signal, for the scale of its offset (SI units)
OFFSET_SCALE = {'steering_wheel_angle': 0.01, 'steering_wheel_torque': 0.1, 'yaw_rate': 0.01,
                'lateral_acceleration': 0.1, 'sideslip_angle': 0.01, 'speed': 0.1}


class FitNameError(InvalidInput):
    """A name given to --fit that no fit can vary; one line naming it."""


@dataclass(frozen=True)
class Unknown:
    """One fitted quantity: `name` as given, its kind, the signal of an offset or delay, the base
    value the fit starts from, the bounds (SI) and the scale theta = value / scale."""
    name: str
    kind: str
    signal: str
    initial: float
    low: float
    high: float
    scale: float

    @property
    def on_inputs(self) -> bool:
        """Whether a change of it needs the car simulated again (every parameter, and the
        offsets and delays of the input signals); those of outputs only shift the prediction."""
        return self.kind == PARAMETER or self.signal in INPUT_SIGNALS


INPUT_SIGNALS = ('steering_wheel_angle', 'steering_wheel_torque', 'speed')


def resolve(names: list[str], params: Params, inputs: tuple[str, ...],
            outputs: tuple[str, ...]) -> list[Unknown]:
    """The unknowns of `names` on the car `params`, whose measured `inputs` drive it and whose
    `outputs` are fitted. An unknown name, a parameter that is not a number, not of the car,
    or given twice, and an offset or delay of a signal that is neither an input nor a fitted
    output: a FitNameError naming it."""
    if not names:
        raise FitNameError('--fit: name at least one parameter')
    out: list[Unknown] = []
    flat = params.to_flat()
    for name in names:
        if any(u.name == name for u in out):
            raise FitNameError(f"--fit: '{name}' is given twice")
        kind, _, signal = name.partition('.')
        if kind in (OFFSET, DELAY) and name not in SPECS:
            if signal not in inputs + outputs:
                raise FitNameError(
                    f"--fit: '{name}': {signal or '(no signal)'} is not a measured input or a "
                    f"fitted output (inputs: {', '.join(inputs)}; outputs: {', '.join(outputs)})")
            if kind == OFFSET:
                out.append(Unknown(name, OFFSET, signal, 0.0, -math.inf, math.inf,
                                   OFFSET_SCALE.get(signal, 1.0)))
            else:
                out.append(Unknown(name, DELAY, signal, 0.0, -MAX_DELAY, MAX_DELAY, DELAY_SCALE))
            continue
        spec = SPECS.get(name)
        if spec is None:
            raise FitNameError(f"--fit: unknown parameter '{name}' (a parameter of the schema, "
                               'offset.SIGNAL or delay.SIGNAL)')
        if spec.kind is not float:
            raise FitNameError(f"--fit: parameter '{name}' is not a number "
                               f'({spec.kind.__name__}), so it cannot be fitted')
        if name.split('.', 1)[0] not in CAR_GROUPS:
            raise FitNameError(f"--fit: parameter '{name}' is not a property of the car "
                               f"(one of the groups {', '.join(CAR_GROUPS)})")
        value = float(flat[name])
        scale = abs(value) if value != 0.0 else _zero_scale(spec)
        out.append(Unknown(name, PARAMETER, '', value, spec.low, spec.high, scale))
    return out


def _zero_scale(spec) -> float:
    """The scale of a parameter whose base value is 0: a thousandth of its finite range, else 1."""
    if math.isfinite(spec.low) and math.isfinite(spec.high) and spec.high > spec.low:
        return (spec.high - spec.low) * 1e-3
    return 1.0
