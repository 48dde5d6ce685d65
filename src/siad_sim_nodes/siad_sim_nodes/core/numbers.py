"""Type aliases of the physics core."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

Floats = float | Sequence[float] | np.ndarray
"""A number or numbers: a float, a sequence of floats or a numpy array (SI units as stated)."""
