"""catalogue.Series' accessors the KPI code reads through: signal() (a needed signal, or one
line naming the missing one) and where() (the samples of a mask, every signal cut alike)."""
import numpy as np
import pytest

from vehicle_sim.errors import InvalidInput
from vehicle_sim.standard_tests.catalogue import Series


def test_signal_returns_the_array_or_names_the_missing_one():
    t = np.array([0.0, 0.1, 0.2])
    ay = np.array([0.0, 1.0, 2.0])
    s = Series(t=t, lateral_acceleration=ay)
    assert s.signal('lateral_acceleration') is ay
    with pytest.raises(InvalidInput, match='^the series has no yaw_rate signal$'):
        s.signal('yaw_rate')


def test_where_cuts_every_present_signal_and_keeps_missing_ones_missing():
    s = Series(t=np.array([0.0, 0.1, 0.2, 0.3]), speed=np.array([10.0, 11.0, 12.0, 13.0]),
               yaw_rate=np.array([0.0, 0.01, 0.02, 0.03]))
    cut = s.where(s.t >= 0.15)
    assert cut.t.tolist() == [0.2, 0.3]
    assert cut.signal('speed').tolist() == [12.0, 13.0]
    assert cut.signal('yaw_rate').tolist() == [0.02, 0.03]
    assert cut.lateral_acceleration is None and cut.x is None
