"""railvib: nonlinear steady-state vibration of railway vehicles and of linear structures
with local nonlinear elements, by condensed harmonic balance, arc-length continuation and
Floquet stability — the library behind the ``railvib`` command, from Python.

    >>> import railvib
    >>> p = railvib.Vehicle(preset="paper", beta=5, omega_norm=(0.95, 1.12))
    >>> curve = p.frc()                       # every branch, with Floquet stability
    >>> curve.columns["gamma_c"].max()        # numpy arrays, in frc.csv's row order
    >>> curve.to_pandas()                     # the columns of frc.csv
    >>> curve.plot()                          # as frc.png: unstable dashed, folds marked

Make a problem with :func:`load` (a TOML file, a dict, or the default vehicle),
:func:`Vehicle` or :func:`System` (numpy or scipy.sparse matrices); run it with
:meth:`Problem.frc`, :meth:`Problem.speed`, :meth:`Problem.continuation`,
:meth:`Problem.map`, :meth:`Problem.modes` and :meth:`Problem.verify`. Conventions (SI
units, Fourier order ``[x₀, x_c1, x_s1, …]``, no ½ on the mean) are the library's.
"""

from ._railvib import __version__
from ._curve import Curve, ParamCurve, SpeedMap
from ._errors import (
    BuildError,
    ConfigError,
    ContinuationError,
    ContinuationStopped,
    Interrupted,
    PostProcessingError,
    RailvibError,
)
from ._problem import Problem, System, Vehicle, load

__all__ = [
    "__version__",
    "load",
    "Vehicle",
    "System",
    "Problem",
    "Curve",
    "ParamCurve",
    "SpeedMap",
    "RailvibError",
    "ConfigError",
    "BuildError",
    "ContinuationError",
    "ContinuationStopped",
    "Interrupted",
    "PostProcessingError",
]
