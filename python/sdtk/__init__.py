"""sdtk: discrete-time, sampled-data control (LQR, H2, discretization, identification).

numpy arrays in and out; the library's errors are raised as sdtk.InputError (bad input, also a
ValueError) and sdtk.NumericalError (a numerical precondition, also an ArithmeticError), with the
library's messages. docs/python.md has a worked example.

    >>> import numpy as np, sdtk
    >>> plant = sdtk.qball.x_position()              # the QBall-X4 X subsystem (3.32)
    >>> sampled = sdtk.c2d(plant, 0.002)             # ZOH at 500 Hz
    >>> K, X, eig = sdtk.dlqr(sampled.A, sampled.B, np.eye(5), np.eye(1))
    >>> report = sdtk.compare(rates_hz=[1000, 500, 100])   # as `sdtk compare --json`
"""
from ._sdtk import *  # noqa: F401,F403
from ._sdtk import qball  # noqa: F401
from . import _sdtk


def _fields_repr(self):
    """Every field of a result with its value, so that print(sdtk.dlqr(...)) shows the gain."""
    import numpy as np

    lines = [type(self).__name__ + "("]
    for name, attr in vars(type(self)).items():
        if not isinstance(attr, property) or name in ("gain",):  # KalmdDesign.gain repeats L, M, P, Z, eig
            continue
        value = getattr(self, name)
        text = np.array2string(value, prefix="    " + name + "=") if isinstance(value, np.ndarray) else repr(value)
        lines.append(f"    {name}={text},")
    return "\n".join(lines) + "\n)"


for _result in (_sdtk.RiccatiSolution, _sdtk.LqrdDesign, _sdtk.KalmanGain, _sdtk.DiscreteKalmanGain, _sdtk.KalmdDesign,
                _sdtk.H2Design, _sdtk.H2LmiDesign, _sdtk.ControllerFile):
    _result.__repr__ = _fields_repr
del _result

__version__ = "0.1.0"
