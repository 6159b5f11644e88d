"""Seeded fractal relief by spectral synthesis (the Fourier filtering method of Saupe, *The Science
of Fractal Images*, 1988, ch. 2): white noise filtered to an isotropic power spectrum
P(k) ~ |k|^-beta. For a surface beta = 2 H + 2 with the Hurst exponent H, and its fractal dimension
is D = 3 - H; eroded mountain relief has H about 0.6-0.8 (D 2.2-2.4), so beta about 3.2-3.6.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import map_coordinates


@dataclass(frozen=True)
class SpectralNoise:
    """A fractal height field of unit RMS over a square lattice, sampled bilinearly anywhere.

    ``x0_m, y0_m``: the lattice's south-west corner [m]; ``size_m``: its side [m]; ``cell_m``: its
    spacing [m]; ``beta``: the spectral exponent; ``longest_m`` / ``shortest_m``: the band of
    wavelengths kept [m] (the broad relief is drawn by hand, the finest is below the DEM's cell).
    """

    seed: int
    x0_m: float
    y0_m: float
    size_m: float
    cell_m: float = 20.0
    beta: float = 3.2
    longest_m: float = 1500.0
    shortest_m: float = 40.0

    def lattice(self) -> np.ndarray:
        n = int(round(self.size_m / self.cell_m))
        rng = np.random.default_rng(self.seed)
        white = rng.standard_normal((n, n))
        k = np.fft.fftfreq(n, d=self.cell_m)  # cycles per metre
        kx, ky = np.meshgrid(k, k)
        kk = np.hypot(kx, ky)
        band = (kk >= 1.0 / self.longest_m) & (kk <= 1.0 / self.shortest_m)
        amplitude = np.zeros_like(kk)
        amplitude[band] = kk[band] ** (-self.beta / 2.0)
        field = np.real(np.fft.ifft2(np.fft.fft2(white) * amplitude))
        return field / field.std()

    def sample(self, x_m, y_m, lattice: np.ndarray | None = None) -> np.ndarray:
        """The field at ENU (x, y) [m] (bilinear; points outside the lattice take its edge)."""
        grid = self.lattice() if lattice is None else lattice
        x, y = np.broadcast_arrays(np.asarray(x_m, dtype=float), np.asarray(y_m, dtype=float))
        rows = (y - self.y0_m) / self.cell_m
        cols = (x - self.x0_m) / self.cell_m
        return map_coordinates(grid, [rows.ravel(), cols.ravel()], order=1, mode="nearest").reshape(x.shape)
