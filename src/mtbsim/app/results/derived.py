"""Files derived from a saved result folder: its figures redrawn (``mtbsim plot``), the
animation (``mtbsim animate``) and the HTML report (``mtbsim report``); the drawing is
:mod:`mtbsim.app.figures`'s, the reading and the atomic writing are the results'."""

import tempfile
from pathlib import Path

from mtbsim.app.config.extras import require
from mtbsim.app.config.loading import ConfigError
from mtbsim.app.figures.animate import render, write_frames
from mtbsim.app.figures.plots import save_figures
from mtbsim.app.figures.report import render_html, render_population_html
from mtbsim.app.results.population_io import (
    PopulationScene,
    is_population,
    load_population,
    population_figures,
)
from mtbsim.app.results.result import OutputError, record_files
from mtbsim.app.results.saved import atomic, load_result, output_path


def plot_saved(directory: str | Path, out: str | Path | None = None, fmt: str = "png",
               dpi: float = 100, inset: tuple[float, float] | None = None,
               force: bool = False) -> list[Path]:
    """Redraw every figure of a saved result folder (``mtbsim plot``) into ``out``
    (default: the folder itself) without simulating. A population folder gives its
    :data:`~mtbsim.app.results.population_io.POPULATION_FIGURES` (the microscope's
    view of every track and the population metrics).

    Raises
    ------
    OutputError
        When ``out`` is another folder that holds files and ``force`` is not set (its
        files could be figures of the same name, and would be replaced).
    """
    population = is_population(directory)
    result = None if population else load_result(directory)
    out = Path(directory) if out is None else Path(out)
    if (not force and out.is_dir() and not out.samefile(directory)
            and any(out.iterdir())):
        raise OutputError(f"{out}: exists and is not empty; --force writes the figures "
                          "into it (replacing files of the same name)")
    out.mkdir(parents=True, exist_ok=True)
    if population:
        files = population_figures(load_population(directory), out, fmt=fmt, dpi=dpi)
    else:
        files = save_figures(result.series(), out, scenario=result.scenario, fmt=fmt,
                             dpi=dpi, inset=inset)
    record_files(out, [f.name for f in files])  # in a result folder: mtbsim's own files
    return files


def animate(directory: str | Path, out: str | Path | None = None, speed: float = 1.0,
            fps: int = 25, force: bool = False) -> str:
    """Render the animation of the result folder ``directory`` (``mtbsim animate``)."""
    if not speed > 0 or fps < 1:
        raise ConfigError("--speed must be positive and --fps at least 1")
    path = output_path(out, Path(directory) / "animation.mp4", (".mp4", ".gif"), force)
    if path.suffix.lower() == ".mp4":
        require("animate", "mtbsim animate to .mp4 (a .gif needs no extra)")
    if is_population(directory):
        scene = PopulationScene(Path(directory))
        with atomic(path) as tmp:
            frames = write_frames(scene, tmp, speed=speed, fps=fps)
        return f"{frames} frames ({frames / fps:.3g} s at {fps} fps) -> {path}"
    result = load_result(directory)
    with atomic(path) as tmp:
        frames = render(result, tmp, speed=speed, fps=fps)
    return f"{frames} frames ({frames / fps:.3g} s at {fps} fps) -> {path}"


def write_report(directory: str | Path, out: str | Path | None = None,
                 force: bool = False) -> Path:
    """Write the HTML report of the result folder ``directory`` to ``out`` (default:
    ``directory/report.html``); an existing file is kept unless ``force``. A
    population folder gives :func:`~mtbsim.app.figures.report.render_population_html`
    with its figures drawn afresh."""
    directory = Path(directory)
    if is_population(directory):
        population = load_population(directory)
        path = output_path(out, directory / "report.html", (".html", ".htm"), force)
        with tempfile.TemporaryDirectory() as tmp:
            figures = [(f.stem, f.read_bytes())
                       for f in population_figures(population, Path(tmp))]
        text = render_population_html(population, directory, figures)
    else:
        result = load_result(directory)
        path = output_path(out, directory / "report.html", (".html", ".htm"), force)
        text = render_html(result, directory)
    with atomic(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path
