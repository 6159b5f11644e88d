"""Radio propagation: the Longley-Rice ITM (point-to-point) and per-step link analysis.

A plain library: it knows nothing of Prefect or of the planner; it reads terrain through the
terrain stage's profile query.
"""

from .itm import ItmInputError, ItmResult, p2p_loss, p2p_loss_cr
from .links import LinkInputError, RadioConfig, analyse_links
from .radio import RadioParameters

__all__ = ["ItmInputError", "ItmResult", "LinkInputError", "RadioConfig", "RadioParameters", "analyse_links", "p2p_loss", "p2p_loss_cr"]
