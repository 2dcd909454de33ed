"""Shared paths and helpers for the hsv Python tests (no test reads anything outside the repo)."""

from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[3]
DATA = REPO / "data"


@pytest.fixture
def rng():
    """A seeded generator: every test is deterministic."""
    return np.random.default_rng(20261213)


def central_jacobian(fun, x, h):
    """Central differences of a batched function: fun maps (N, n) -> (N, m); x (N, n); h (N, n)
    steps. Returns (N, m, n)."""
    n = x.shape[1]
    cols = []
    for j in range(n):
        xp = x.copy()
        xm = x.copy()
        xp[:, j] += h[:, j]
        xm[:, j] -= h[:, j]
        cols.append((fun(xp) - fun(xm)) / (2.0 * h[:, j])[:, None])
    return np.stack(cols, axis=-1)
