"""Height above the magnet array from magnetometer readings: H = k / ||B||.

Fields are in µT, heights in cm. ``k`` comes from a calibration; the paper's fit gives k = 8333.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PAPER_K = 8333.0
MIN_FIELD_UT = 1e-6  # a zero reading (a disconnected sensor) must not divide by zero


def field_norm(fields_ut: np.ndarray) -> np.ndarray:
    """||B|| over the last axis."""
    return np.linalg.norm(np.asarray(fields_ut, dtype=float), axis=-1)


def height_from_field(fields_ut: np.ndarray, k: float = PAPER_K) -> np.ndarray:
    """Height (cm) for each field vector (last axis = x, y, z)."""
    return k / np.maximum(field_norm(fields_ut), MIN_FIELD_UT)


def field_norm_for_height(height_cm: np.ndarray, k: float = PAPER_K) -> np.ndarray:
    """The inverse: the field strength a sensor at this height reads."""
    return k / np.asarray(height_cm, dtype=float)


@dataclass(frozen=True)
class CalibrationFit:
    k: float
    rmse_cm: float
    n_points: int


def fit_k(field_norms_ut: np.ndarray, heights_cm: np.ndarray) -> CalibrationFit:
    """Least-squares k for H = k · (1/||B||) from measured (||B||, H) pairs.

    Minimising Σ (H_i − k/B_i)² has the closed form k = Σ(H_i/B_i) / Σ(1/B_i²).
    """
    b = np.asarray(field_norms_ut, dtype=float)
    h = np.asarray(heights_cm, dtype=float)
    if b.shape != h.shape or b.ndim != 1:
        raise ValueError("field norms and heights must be 1-D arrays of the same length")
    if b.size < 2:
        raise ValueError("a calibration needs at least two (field, height) points")
    if not (np.all(np.isfinite(b)) and np.all(np.isfinite(h))):
        raise ValueError("calibration points must be finite numbers")
    if np.any(b <= 0) or np.any(h <= 0):
        raise ValueError("field norms and heights must be positive")
    x = 1.0 / b
    k = float(np.dot(h, x) / np.dot(x, x))
    rmse = float(np.sqrt(np.mean((h - k * x) ** 2)))
    return CalibrationFit(k=k, rmse_cm=rmse, n_points=int(b.size))
