"""Studies: sweeps, and studies at scale on dask.distributed: study files, designs, the
engine, analysis, gain tuning and the `mtbsim sweep`, `study` and `tune` commands
(see ``docs/studies.md``).

The engine needs the ``studies`` extra (dask, SALib, optuna); the study files and the
runs table (:mod:`.spec`, :mod:`.store`, which ``mtbsim sweep`` uses) do not, so the
names below are imported on first use, after :func:`mtbsim.app.config.extras.require`.
"""

import importlib

from mtbsim.app.config.extras import require

_EXPORTS = {"Study": "spec", "load_study": "spec", "parse_study": "spec",
            "read_runs": "store", "StudyResult": "engine", "run_study": "engine"}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module 'mtbsim.app.studies' has no attribute {name!r}")
    if _EXPORTS[name] == "engine":
        require("studies", "studies (mtbsim study, mtbsim tune, mtbsim.run_study)")
    return getattr(importlib.import_module(f"mtbsim.app.studies.{_EXPORTS[name]}"), name)
