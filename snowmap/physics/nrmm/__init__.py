"""NRMM cold-regions snow mobility model (the "Recent Improvements to Snow Mobility
Algorithms" seed, ERDC-CRREL).

``sinkage`` (Eqs. 1-11), ``resistance`` (Eqs. 12-25, rolling, grade, chains),
``traction`` (snowmap's traction model, documented there), ``speed`` (power limit),
``validity`` (fitted ranges, note 7) and ``model`` (:func:`nrmm_point`, the entry point).
"""

from snowmap.physics.nrmm.model import NrmmResult, contact_length, nrmm_point

__all__ = ["NrmmResult", "contact_length", "nrmm_point"]
