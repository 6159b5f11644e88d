"""The radio parameters of the link analysis, one model for the scenario file, the link analysis and
the ITM's defaults: frequency, polarisation, ground, refractivity, climate, variability and the
terrain profiles' spacing."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator


class RadioParameters(BaseModel):
    """Radio parameters of the link analysis (Table 4), in the ranges NTIA documents for the ITM:
    frequency 20-20 000 MHz, polarization 0 (horizontal) or 1 (vertical), relative permittivity
    epsilon > 1, conductivity sigma > 0 S/m, surface refractivity N_0 250-400 N-units, climate 1-7,
    mdvar 0-3 plus 10 or 20, the three percentages strictly between 0 and 100. The defaults are the
    paper's Table 4 (SPLAT!'s parameters; SPLAT! runs ITM with mdvar 12). A scenario's ``[radio]``
    table is this model; the link analysis reads it (:class:`propagation.links.RadioConfig`)."""

    model_config = ConfigDict(extra="forbid", frozen=True, use_attribute_docstrings=True)

    f_mhz: float = Field(2400.0, ge=20.0, le=20000.0)
    """ITM frequency, 20-20 000"""
    polarization: Literal[0, 1] = 0
    """0 horizontal, 1 vertical"""
    epsilon: float = Field(15.0, gt=1.0)
    """ground relative permittivity (> 1)"""
    sigma_s_per_m: float = Field(0.005, gt=0.0)
    """ground conductivity (> 0)"""
    n0: float = Field(301.0, ge=250.0, le=400.0)
    """surface refractivity [N-units], 250-400"""
    climate: int = Field(6, ge=1, le=7)
    """ITM radio climate 1-7"""
    mdvar: int = 12
    """ITM mode of variability: 0-3, plus 10 or 20"""
    time_pct: float = Field(50.0, gt=0.0, lt=100.0)
    """ITM time reliability, in (0, 100)"""
    location_pct: float = Field(50.0, gt=0.0, lt=100.0)
    """ITM location reliability, in (0, 100)"""
    situation_pct: float = Field(50.0, gt=0.0, lt=100.0)
    """ITM confidence, in (0, 100)"""
    profile_spacing_m: float = Field(10.0, gt=0.0)
    """largest spacing of the terrain profiles"""

    @field_validator("mdvar")
    @classmethod
    def _mdvar(cls, v):
        if v % 10 > 3 or v // 10 not in (0, 1, 2) or v < 0:
            raise ValueError(f"mdvar {v} must be 0-3, plus 10 or 20 (ITM's mode of variability)")
        return v

    def itm_parameters(self) -> dict:
        """The keyword arguments of :func:`propagation.itm.p2p_loss` (everything but the profile spacing)."""
        return self.model_dump(exclude={"profile_spacing_m"})
