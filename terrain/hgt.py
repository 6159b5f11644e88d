"""SRTM ``.hgt`` tiles: georeferencing from the file name.

An SRTM tile is named after its south-west corner (``N63E010.hgt``) and is *pixel-is-point*: the
first sample's centre lies on the whole degree (63 + 1 deg N, 10 deg E for the top-left sample),
so the raster's outer edge lies half a cell beyond the whole degrees. Heights are metres above the
EGM96 geoid; -32768 marks a void.
"""

from __future__ import annotations

import re
from pathlib import Path

from .errors import DemReadError

HGT_VERTICAL_DATUM = "EGM96 geoid (SRTM, metres above mean sea level)"
HGT_VOID = -32768
_NAME = re.compile(r"^([NS])(\d{2})([EW])(\d{3})$", re.IGNORECASE)


def is_hgt(path: str | Path) -> bool:
    return Path(path).suffix.lower() == ".hgt"


def hgt_first_sample_centre(path: str | Path) -> tuple[float, float]:
    """(lon, lat) [deg] of the centre of the tile's top-left sample, from its file name."""
    match = _NAME.match(Path(path).stem)
    if not match:
        raise DemReadError("an SRTM .hgt tile must be named like N63E010.hgt (its south-west corner) "
                           "so that it can be georeferenced", path=path)
    ns, lat, ew, lon = match.groups()
    lat_sw = int(lat) * (1 if ns.upper() == "N" else -1)
    lon_sw = int(lon) * (1 if ew.upper() == "E" else -1)
    return float(lon_sw), float(lat_sw + 1)
