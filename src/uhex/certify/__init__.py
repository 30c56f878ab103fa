"""Certified designs: constraints proven to hold at every pose of the continuous finger motion.

:func:`certify` decides each design by second-order Taylor enclosures over adaptively bisected pose
cells (method, guarantee and tolerance: ``docs/certified.md``); :mod:`.transmission` gives
the transmission angles (sampled, and certified lower bounds); :mod:`.windows` derives slider
windows and a transmission threshold from the published designs' continuous motion.
"""
from .check import MIN_CELL_DEG, CertifiedResult, certify, warm_up
from .constraints import Options
from .transmission import certified_min_transmission, min_transmission, transmission_angles

__all__ = ["MIN_CELL_DEG", "Options", "CertifiedResult", "certify", "certified_min_transmission", "min_transmission",
           "transmission_angles", "warm_up"]
