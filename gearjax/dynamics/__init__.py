"""Dynamics: the DTE equation, periodic steady state, Floquet stability, marching, spectra."""

from .march import MarchResult as MarchResult
from .march import SolverError as SolverError
from .march import march as march
from .model import DTEModel as DTEModel
from .model import Operating as Operating
from .model import rpm as rpm
from .periodic import PeriodicResponse as PeriodicResponse
from .periodic import UnstableError as UnstableError
from .periodic import periodic_response as periodic_response
from .post import dte_statistics as dte_statistics
from .post import order_amplitudes as order_amplitudes
from .post import pair_forces as pair_forces
from .post import sample_steady_state as sample_steady_state
from .post import spectrum as spectrum
from .two_dof import march_two_dof as march_two_dof
