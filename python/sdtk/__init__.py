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

__version__ = "0.1.0"
