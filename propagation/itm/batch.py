"""A batch of ITM terrain profiles of different lengths, stored ragged in one flat array."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from terrain.errors import DtnplanError


class ItmInputError(DtnplanError, ValueError):
    """An input ITM cannot evaluate; the message names the link index and the value."""


@dataclass(frozen=True, eq=False)
class ProfileBatch:
    """``n`` profiles: link k's elevations [m] are ``elev_m[offsets[k]:offsets[k + 1]]``.

    ``n_int`` (n,) intervals and ``xi_m`` (n,) spacing [m] per link, as ITM's pfl[0] and pfl[1].
    """

    offsets: np.ndarray
    elev_m: np.ndarray
    n_int: np.ndarray
    xi_m: np.ndarray

    @property
    def n(self) -> int:
        return len(self.n_int)

    @property
    def starts(self) -> np.ndarray:
        return self.offsets[:-1]

    @cached_property
    def segment(self) -> np.ndarray:
        """Link index of every flat element."""
        return np.repeat(np.arange(self.n), np.diff(self.offsets))

    @cached_property
    def local(self) -> np.ndarray:
        """Index of every flat element within its profile (0 at the transmitter)."""
        return np.arange(len(self.elev_m)) - self.offsets[self.segment]

    def first(self) -> np.ndarray:
        return self.elev_m[self.starts]

    def last(self) -> np.ndarray:
        return self.elev_m[self.offsets[1:] - 1]

    def segment_sum(self, values: np.ndarray) -> np.ndarray:
        return np.add.reduceat(values, self.starts)

    def slice(self, lo: int, hi: int) -> "ProfileBatch":
        """Links lo..hi-1 as a batch of their own."""
        a, b = int(self.offsets[lo]), int(self.offsets[hi])
        return ProfileBatch(offsets=self.offsets[lo:hi + 1] - a, elev_m=self.elev_m[a:b], n_int=self.n_int[lo:hi],
                            xi_m=self.xi_m[lo:hi])

    @classmethod
    def from_profiles(cls, profiles) -> "ProfileBatch":
        """From a ``terrain.Profiles`` or a sequence of pfl lists [intervals, spacing m, elevations...]."""
        if hasattr(profiles, "offsets") and hasattr(profiles, "heights_m"):
            return cls._checked(np.asarray(profiles.offsets, dtype=np.int64), np.asarray(profiles.heights_m, float),
                                np.asarray(profiles.n_intervals, dtype=np.int64),
                                np.asarray(profiles.spacing_m, dtype=float))
        pfls = [np.asarray(p, dtype=float) for p in profiles]
        if not pfls:
            raise ItmInputError("no profiles given")
        n_int = np.empty(len(pfls), dtype=np.int64)
        xi = np.empty(len(pfls))
        for k, p in enumerate(pfls):
            if p.ndim != 1 or len(p) < 4:
                raise ItmInputError(f"link {k}: a profile needs [intervals, spacing, >= 2 elevations], "
                                    f"got {len(p)} values")
            if not (p[0] >= 1 and float(p[0]).is_integer()):
                raise ItmInputError(f"link {k}: number of intervals pfl[0] = {p[0]!r} must be a whole number >= 1")
            if len(p) != int(p[0]) + 3:
                raise ItmInputError(f"link {k}: pfl[0] = {int(p[0])} intervals needs {int(p[0]) + 1} elevations, "
                                    f"got {len(p) - 2}")
            n_int[k], xi[k] = int(p[0]), p[1]
        offsets = np.concatenate([[0], np.cumsum(n_int + 1)])
        return cls._checked(offsets, np.concatenate([p[2:] for p in pfls]), n_int, xi)

    @classmethod
    def _checked(cls, offsets, elev, n_int, xi) -> "ProfileBatch":
        bad = np.nonzero(~(np.isfinite(xi) & (xi > 0)))[0]
        if len(bad):
            raise ItmInputError(f"link {bad[0]}: profile spacing {float(xi[bad[0]])!r} m must be positive")
        finite = np.isfinite(elev)
        if not finite.all():
            k = int(np.searchsorted(offsets, np.nonzero(~finite)[0][0], side="right") - 1)
            raise ItmInputError(f"link {k}: terrain profile holds a non-finite elevation")
        if (n_int < 1).any():
            k = int(np.nonzero(n_int < 1)[0][0])
            raise ItmInputError(f"link {k}: a profile needs at least one interval")
        return cls(offsets=offsets, elev_m=elev, n_int=n_int, xi_m=xi)
