"""The choice of hydrodynamic model (``[hydro]`` table of a scenario)."""

from typing import Literal

from pydantic import field_validator

from mtbsim.model.hydro_models import HYDRO_MODEL_NAMES
from mtbsim.model.records import Record
from mtbsim.physics.hydro.stokeslets import MIN_RESOLUTION

MAX_RESOLUTION = 16
"""Finest resolution accepted (about 10^4 unknowns near the wall)."""


class Hydro(Record):
    """Which hydrodynamic model gives the swimmer's resistance and propulsion."""

    model: Literal[HYDRO_MODEL_NAMES] = "calibrated"
    """The models of ``HYDRO_MODELS`` (``model/hydro_models.py``). Default
    ``calibrated`` (the species' tail rates are set for it). ``rft``: resistive-force
    theory for the flagellum and sphere wall factors for the head (docs/model.md);
    ``calibrated``: tables of the regularized-Stokeslet reference interpolated at run
    time (built once per geometry, cached on disk); ``reference``: the
    regularized-Stokeslet solve itself, pose by pose (validation; not time-stepped)."""
    resolution: int = 6
    """Resolution of the reference (head rings ``n``, flagellum ``2n`` segments per
    turn). The reference is solved at ``n`` and ``n + 2`` and extrapolated in the
    resolution (error ``~ n^-2.5``); from 6 the near-wall yaw rate is within 3 % and
    the free speed within 0.5 % of the converged values (docs/validation.md)."""

    new_shape: Literal["build", "transfer", "carry"] = "build"
    """How the ``calibrated`` model gets the table of a cell shape that is neither
    shipped nor cached. ``build``: the whole table from the reference (11-30 min once
    per shape, cached on disk; announced with its expected time). ``carry``
    (seconds): within the shape envelope (every length within 0.5-1.5 times MSR-1's
    or AMB-1's after a uniform scaling; resolution 6) the free space from the
    reference (exact) and the wall's excess carried from the shipped shapes
    (docs/model.md); near the wall a rough model (speed median 3.8 %, worst ~100 %
    off at random shapes, docs/validation.md). ``transfer``: the carried table
    corrected by the shape's own reference at 90 coarse wall nodes (541 samples, each
    extrapolated from resolutions 4 and 6: about a minute idle on a 2-core machine, once
    per shape, cached; 100 of 100 random near-wall samples within every tolerance,
    docs/validation.md). Outside the envelope
    both build the table as for ``build``."""

    @field_validator("resolution")
    @classmethod
    def _check_resolution(cls, n):
        if not MIN_RESOLUTION <= n <= MAX_RESOLUTION:
            raise ValueError(f"must be between {MIN_RESOLUTION} (coarser is not "
                             f"meaningful) and {MAX_RESOLUTION}")
        return n
