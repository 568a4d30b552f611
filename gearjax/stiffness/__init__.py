"""Mesh stiffness models: equal sharing, potential energy, loaded tooth contact, tables, ISO."""

from ._model import Scaled as Scaled
from ._model import StiffnessModel as StiffnessModel
from ._model import evaluate as evaluate
from ._model import evaluate_chunked as evaluate_chunked
from ._model import mean_stiffness as mean_stiffness
from ._model import scale_to_mean as scale_to_mean
from .energy import PotentialEnergy as PotentialEnergy
from .energy import compliance_terms as compliance_terms
from .energy import single_pair_stiffness as single_pair_stiffness
from .ideal import EqualSharing as EqualSharing
from .iso6336 import iso6336_stiffness as iso6336_stiffness
from .ltca import LoadedContact as LoadedContact
from .ltca import TipRelief as TipRelief
from .tables import PairCurve as PairCurve
from .tables import load_pair_curve as load_pair_curve
from .tables import load_static_analysis as load_static_analysis
from .tabulated import Tabulated as Tabulated
