"""The shipped shapes' reference (extrapolated from resolutions 4 and 6) at the coarse
nodes of the transfer's correction (``mtbsim/hydro_tables/<key>-coarse.npz``,
:mod:`mtbsim.simulate.hydro_correction`): ``python benchmarks/shape_coarse_sources.py``
(1-4 minutes per shape on 2 cores). ``tests/test_shape_correction.py`` re-solves
one node, so the files cannot drift from the reference they name."""

import argparse
from pathlib import Path

import numpy as np

from mtbsim.model.shape_envelope import SHIPPED_RESOLUTION, shipped_geometries
from mtbsim.physics.hydro.shape_correction import COARSE_GAPS, COARSE_PITCHES, COARSE_PSI
from mtbsim.simulate.hydro_cache import table_key
from mtbsim.simulate.hydro_correction import coarse_resolutions, coarse_samples

OUT = Path(__file__).resolve().parents[1] / "src" / "mtbsim" / "hydro_tables"


def write(path: Path, samples: np.ndarray, free: np.ndarray, resolution: int) -> None:
    """The file :func:`~mtbsim.simulate.hydro_correction.shipped_coarse` reads."""
    np.savez(path, samples=samples, free=free, gaps=np.array(COARSE_GAPS),
             pitches=np.array(COARSE_PITCHES), psi=np.array(COARSE_PSI),
             resolutions=np.array(coarse_resolutions(resolution)))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    for name, g in shipped_geometries().items():
        samples, free = coarse_samples(g, SHIPPED_RESOLUTION, args.workers)
        path = OUT / f"{table_key(g, SHIPPED_RESOLUTION)}-coarse.npz"
        write(path, samples, free, SHIPPED_RESOLUTION)
        print(f"{name}: wrote {path}")


if __name__ == "__main__":
    main()
