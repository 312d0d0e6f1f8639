"""frw: ride dynamics of a tracked vehicle with flexible road wheels.

>>> import frw
>>> run = frw.simulate(frw.Scenario(mode="paper", duration=2.0))
>>> run["body_acc"].shape
(401,)
"""

from . import comfort, modal, road, spectra, wheel
from ._frw import CHANNELS, __version__
from .command import command, design, design_evaluate
from .diagnose import Diagnosis, Measurement, diagnose, twin
from .errors import FileError, FrwError, InputError
from .run import Run, read_log, simulate
from .scenario import Scenario
from .sweep import limits, sweep, sweep_iter

__all__ = [
    "CHANNELS",
    "Diagnosis",
    "Measurement",
    "FileError",
    "FrwError",
    "InputError",
    "Run",
    "Scenario",
    "__version__",
    "comfort",
    "command",
    "design",
    "design_evaluate",
    "diagnose",
    "modal",
    "read_log",
    "road",
    "simulate",
    "spectra",
    "sweep",
    "sweep_iter",
    "limits",
    "twin",
    "wheel",
]
