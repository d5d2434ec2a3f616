"""Identification: fit a car's parameters to its measured records, with confidence (no ROS).

`identify(records, params, fit, ...)` reads bags or CSV files (as `vehicle_sim_test evaluate`),
replays their measured steering input and speed on candidate cars, fits the named parameters
and sensor nuisances (offsets, delays) by weighted least squares and says what the data
determine; `vehicle_sim_identify` (cli.py) writes identified.yaml, fit.json and report.html.
docs/identification.md: which manoeuvres identify what, and a worked example.

* names.py           the unknowns a fit may vary: schema parameters, offset.SIGNAL, delay.SIGNAL
* experiment.py      one record as the model's command table; many cars in one batch call
* gather.py          the restarts' simulations gathered into common batch calls
* fit.py             the residuals, their Jacobian, least_squares, restarts, noise weights
* uncertainty.py     standard errors, intervals, correlations, identifiability warnings
* identification.py  the API: identify() -> Identification (fit.json's content)
* output.py, report.py, cli.py   the files and the executable
"""
from .identification import Identification, NotConverged, identify  # noqa: F401
from .names import FitNameError  # noqa: F401
