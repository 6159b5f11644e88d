"""A TIN saved to and loaded from an ``.npz`` file (exactly, atomically)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .atomic import atomic_path
from .tin import Tin


def save_tin(tin: Tin, path: str | Path) -> Path:
    with atomic_path(path, suffix=".npz") as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, vertices_m=tin.vertices_m, triangles=tin.triangles, lift_m=tin.lift_m,
                     metrics=np.array([tin.max_error_m, tin.max_below_m, tin.max_above_m,
                                       np.nan if tin.max_above_focus_m is None else tin.max_above_focus_m]),
                     stop_reason=np.array(tin.stop_reason))
    return Path(path)


def load_tin(path: str | Path) -> Tin:
    with np.load(path) as z:
        err, below, above, *focus = z["metrics"]  # (the focus's height above: files since 2026-12-22)
        in_focus = float(focus[0]) if focus and np.isfinite(focus[0]) else None
        return Tin(vertices_m=z["vertices_m"], triangles=z["triangles"], lift_m=z["lift_m"], max_error_m=float(err),
                   max_below_m=float(below), max_above_m=float(above), stop_reason=str(z["stop_reason"]),
                   max_above_focus_m=in_focus)
