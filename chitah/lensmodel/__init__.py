"""Lens models and the source-plane fits of Chan et al. (2015), Sections 2.3-2.4.

``fit_sie`` and ``fit_sis`` implement Contract 4 of the design: see
:mod:`chitah.lensmodel.fit`.  The analytic profiles live in
:mod:`chitah.lensmodel.profiles`.
"""

from .fit import (
    LensFit,
    LensFitBatch,
    fit_sie,
    fit_sie_batch,
    fit_sie_double_batch,
    fit_sis,
    fit_sis_batch,
)
from .profiles import (
    shear_deflection,
    shear_hessian,
    sie_deflection,
    sie_hessian,
    sie_kappa,
    sie_potential,
    sis_deflection,
    sis_hessian,
)

__all__ = [
    "LensFit",
    "LensFitBatch",
    "fit_sie",
    "fit_sie_batch",
    "fit_sie_double_batch",
    "fit_sis",
    "fit_sis_batch",
    "shear_deflection",
    "shear_hessian",
    "sie_deflection",
    "sie_hessian",
    "sie_kappa",
    "sie_potential",
    "sis_deflection",
    "sis_hessian",
]
