"""Studies at scale on dask.distributed: study files, designs, the engine, analysis and
gain tuning (see ``docs/studies.md``)."""

from mtbsim.app.studies.engine import StudyResult, run_study
from mtbsim.app.studies.spec import Study, load_study, parse_study
from mtbsim.app.studies.store import read_runs

__all__ = ["Study", "StudyResult", "load_study", "parse_study", "read_runs", "run_study"]
