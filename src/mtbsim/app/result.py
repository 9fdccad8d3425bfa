"""The self-describing result of a run and its atomic saving."""

import json
import shutil
import tempfile
from pathlib import Path

from mtbsim.app.config import build_scenario, scenario_to_toml
from mtbsim.model.scenario import Scenario

NETCDF_ENGINE = "h5netcdf"


class Result:
    """Time series, metrics and the resolved scenario of one run.

    Attributes
    ----------
    dataset : xarray.Dataset
        Named time series, each with a ``units`` attribute; the attributes of the
        dataset carry the resolved scenario (TOML), the mtbsim version and the seed.
        A result streamed to disk opens its file lazily on first access.
    metrics : dict
        Scalar summaries (SI units in the key names).
    scenario : Scenario
        The resolved scenario that produced the run.
    """

    def __init__(self, dataset, metrics: dict, scenario: Scenario,
                 path: Path | None = None):
        self._dataset = dataset
        self._path = None if path is None else Path(path)
        self.metrics = metrics
        self.scenario = scenario

    @property
    def dataset(self):
        """The time series as an :class:`xarray.Dataset`."""
        if self._dataset is None:
            import xarray as xr

            self._dataset = xr.open_dataset(self._path, engine=NETCDF_ENGINE)
        return self._dataset

    def series(self) -> dict:
        """The time series as ``{name: numpy array}`` (what the figures consume)."""
        if self._dataset is None:
            import h5py

            with h5py.File(self._path, "r") as f:
                return {k: f[k][()] for k in f if f[k].ndim >= 1 and k not in
                        ("xyz", "wxyz", "joint")}
        return {k: v.values for k, v in self.dataset.variables.items()}

    def close(self) -> None:
        """Release the file behind a streamed result."""
        if self._dataset is not None and self._path is not None:
            self._dataset.close()

    def save(self, directory: str | Path, figures: bool = True) -> Path:
        """Write ``result.nc``, ``metrics.json``, ``scenario.toml`` and the figures.

        The files are written into a temporary folder beside ``directory`` and moved in
        place at the end, so an interrupted save leaves no half-written result.
        """
        from mtbsim.app.plots import save_figures

        directory = Path(directory)
        directory.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{directory.name}.", dir=directory.parent))
        try:
            if self._path is not None:
                shutil.copyfile(self._path, tmp / "result.nc")  # already streamed to disk
            else:
                self.dataset.to_netcdf(tmp / "result.nc", engine=NETCDF_ENGINE)
            (tmp / "metrics.json").write_text(json.dumps(self.metrics, indent=2) + "\n")
            (tmp / "scenario.toml").write_text(scenario_to_toml(self.scenario))
            if figures:
                save_figures(self.series(), tmp)
                if self.scenario.mode == "closed-loop":
                    from mtbsim.app.rig_plots import rig_figure

                    rig_figure(self.series(), self.scenario, tmp)
            if directory.exists():
                shutil.rmtree(directory)
            tmp.rename(directory)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        return directory

    @classmethod
    def load(cls, directory: str | Path) -> "Result":
        """Read a saved result back."""
        import tomllib

        import xarray as xr

        directory = Path(directory)
        dataset = xr.load_dataset(directory / "result.nc", engine=NETCDF_ENGINE)
        metrics = json.loads((directory / "metrics.json").read_text())
        tree = tomllib.loads((directory / "scenario.toml").read_text())
        return cls(dataset, metrics, build_scenario(tree))
