"""The head's surface points (:func:`spheroid_surface`) against the ring-by-ring
construction they replaced: the vectorised ring step gives the same points, bit for
bit, at random shapes, resolutions and poses (with and without the wall's grading).

``reference_surface`` is the former implementation, kept here as the reference (a Python
loop over the 2000 meridian samples for the ring step, ~0.03 s a call).
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mtbsim.physics.hydro.stokeslets import (
    EPS_SURFACE,
    MIN_WALL_SPACING,
    WALL_GRADING,
    spheroid_surface,
)


def reference_surface(
    a: float, b: float, n_rings: int, R: np.ndarray | None = None, centre: np.ndarray | None = None,
    z_wall: float = 0.0, wall: bool = False, grading: float = WALL_GRADING,
    min_wall_spacing: float = MIN_WALL_SPACING,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The former spheroid_surface (ring step by a loop over the meridian)."""
    R = np.eye(3) if R is None else np.asarray(R, dtype=float)
    centre = np.zeros(3) if centre is None else np.asarray(centre, dtype=float)
    t = np.linspace(0.0, np.pi, 2001)
    tm = 0.5 * (t[1:] + t[:-1])
    dsm = np.hypot(np.diff(a * np.cos(t)), np.diff(b * np.sin(t)))
    phi = np.linspace(0.0, 2.0 * np.pi, 721)
    phim = 0.5 * (phi[1:] + phi[:-1])

    def size(x, rho, ang):
        # the smaller principal radius of curvature of the surface there
        q = np.sqrt((a * rho / b) ** 2 + (b * x / a) ** 2)
        curv = np.minimum(q**3 / (a * b), b * q / a)
        h = np.full(np.shape(ang), np.pi * curv / n_rings)
        if not wall:
            return h
        z = centre[2] - z_wall + R[2, 0] * x + rho * (R[2, 1] * np.cos(ang) + R[2, 2] * np.sin(ang))
        wall_h = np.maximum(grading * z, min_wall_spacing * np.pi * b) / n_rings
        return np.minimum(h, wall_h)

    # ring step: the finest size on the ring
    ring_h = np.array([size(a * np.cos(u), b * np.sin(u), phim).min() for u in tm])
    count = np.concatenate(([0.0], np.cumsum(dsm / ring_h)))
    n_r = max(3, round(count[-1]))
    rows, areas = [], []
    for k in range(n_r):
        c_k = (k + 0.5) * count[-1] / n_r
        u = np.interp(c_k, count, t)
        x, rho = a * np.cos(u), b * np.sin(u)
        ds_k = np.interp(u, tm, ring_h) * count[-1] / n_r
        dl = rho * np.diff(phi) / size(x, rho, phim)
        cum = np.concatenate(([0.0], np.cumsum(dl)))
        m = max(3, round(cum[-1]))
        ang = np.interp((np.arange(m) + 0.25 + 0.5 * (k % 2)) * cum[-1] / m, cum, phi)
        step = size(x, rho, ang) * cum[-1] / m
        rows.append(np.column_stack((np.full(m, x), rho * np.cos(ang), rho * np.sin(ang))))
        areas.append(ds_k * step)
    body = np.vstack(rows)
    area = np.concatenate(areas)
    normal = body / np.array([a * a, b * b, b * b])
    normal /= np.linalg.norm(normal, axis=1)[:, None]
    return body @ R.T + centre, EPS_SURFACE * np.sqrt(area), normal @ R.T, area


@pytest.mark.parametrize("seed", range(12))
def test_vectorised_surface_equals_the_ring_loop(seed):
    rng = np.random.default_rng(seed)
    b = rng.uniform(0.15e-6, 0.8e-6)
    a = b * rng.uniform(1.0, 6.0)
    n = int(rng.integers(4, 13))
    cases = [(None, None, False),
             (Rotation.random(random_state=seed).as_matrix(),
              np.array([0.0, 0.0, a * rng.uniform(1.02, 3.0)]), True)]
    for R, centre, wall in cases:
        new = spheroid_surface(a, b, n, R, centre, 0.0, wall)
        old = reference_surface(a, b, n, R, centre, 0.0, wall)
        for x, y in zip(new, old, strict=True):
            assert x.shape == y.shape
            assert np.array_equal(x, y)
