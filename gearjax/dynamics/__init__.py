"""Dynamics: the DTE equation, periodic steady state, Floquet stability, marching, spectra."""

from .model import DTEModel as DTEModel
from .model import Operating as Operating
from .model import rpm as rpm
from .periodic import PeriodicResponse as PeriodicResponse
from .periodic import UnstableError as UnstableError
from .periodic import periodic_response as periodic_response
