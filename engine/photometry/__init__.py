"""Photometry: IES LM-63 and EULUMDAT readers/writers, the C-γ intensity distribution,
analytic distributions, and intensity towards world directions for a placed luminaire."""

from engine.photometry.distribution import (
    IntensityDistribution,
    LuminousOpening,
    TiltData,
    cosine_power,
    isotropic,
    lambertian,
)
from engine.photometry.eulumdat import parse_ldt, read_ldt, write_ldt
from engine.photometry.frame import intensity_toward_cd, local_angles_deg, luminaire_frame
from engine.photometry.ies import parse_ies, read_ies, write_ies

__all__ = [
    "IntensityDistribution",
    "LuminousOpening",
    "TiltData",
    "cosine_power",
    "intensity_toward_cd",
    "isotropic",
    "lambertian",
    "local_angles_deg",
    "luminaire_frame",
    "parse_ies",
    "parse_ldt",
    "read_ies",
    "read_ldt",
    "write_ies",
    "write_ldt",
]
