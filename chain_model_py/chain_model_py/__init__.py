"""chain_model_py: the phenomenological model of a roller-chain final drive.

Pure Python and numpy; no ROS.  Start with :class:`ChainParams` (or
:func:`load_params` for a ROS 2 parameter file), build a :class:`ChainModel`,
then :meth:`ChainModel.evaluate` one operating point,
:meth:`ChainModel.evaluate_array` many, or step a :class:`ChainSimulator`.
"""

from .model import ChainArrays, ChainModel, ChainResult
from .parameters import ChainParams
from .paramfile import ParameterFileError, load_params
from .simulator import ChainSimulator, ChainState
from .specs import PARAMETER_SPECS, ParameterError, ParamSpec

__all__ = [
    "PARAMETER_SPECS",
    "ChainArrays",
    "ChainModel",
    "ChainParams",
    "ChainResult",
    "ChainSimulator",
    "ChainState",
    "ParamSpec",
    "ParameterError",
    "ParameterFileError",
    "load_params",
]
