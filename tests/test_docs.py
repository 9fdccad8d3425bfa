"""The documentation stays true: every Markdown table is well formed, and the README's
commands and Python snippet run as written (issue 21)."""

import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import mtbsim
from mtbsim.app.cli.main import _parser, main

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LONG = {"animate", "study", "tune", "bench"}
"""Commands that take minutes as written (a 448-run study, 300 trials, the benchmark
table, an mp4 of 4 s): parsed and their arguments resolved, not run."""


def _blocks(path: Path, language: str = "") -> list[str]:
    return re.findall(rf"^```{language}\n(.*?)^```", path.read_text(), re.S | re.M)


def _command_blocks() -> list[list[list[str]]]:
    """The ``mtbsim`` commands of each README code block (argv without ``mtbsim``)."""
    out = []
    for block in _blocks(ROOT / "README.md"):
        argvs = [shlex.split(line, comments=True)[1:] for line in block.splitlines()
                 if line.startswith("mtbsim ")]
        if argvs:
            out.append(argvs)
    return out


def _commands() -> list[list[str]]:
    return [argv for block in _command_blocks() for argv in block]


@pytest.mark.parametrize("path", DOCS, ids=lambda p: p.name)
def test_every_markdown_table_has_as_many_cells_as_its_header(path):
    rows, fenced = [], False
    for number, line in enumerate(path.read_text().splitlines(), 1):
        fenced ^= line.startswith("```")
        if fenced or not line.startswith("|"):
            rows = []
            continue
        cells = len(re.split(r"(?<!\\)\|", line.strip())) - 2
        rows.append(cells)
        assert cells == rows[0], f"{path.name}:{number}: {cells} cells, header {rows[0]}"


def test_the_readme_commands_parse_and_name_what_exists(tmp_path, monkeypatch):
    from mtbsim.app.config.loading import preset_names
    from mtbsim.app.studies.spec import load_study

    monkeypatch.chdir(tmp_path)  # an installed package: no checkout around
    commands = _commands()
    assert len(commands) > 15
    for argv in commands:
        args = _parser().parse_args(argv)
        if args.command in ("study", "tune"):
            assert load_study(args.study).name == str(args.study)
        if args.command == "run":
            for name in args.scenarios:
                assert name in preset_names() or name.endswith(".toml"), argv


@pytest.mark.slow
def test_the_readme_commands_run_as_written(tmp_path, monkeypatch, capsys):
    """Each block in a fresh folder; the one that follows ``make run`` after what it
    runs (``mtbsim run-main``)."""
    preset = Path(mtbsim.__file__).parent / "scenarios" / "msr1-bulk.toml"
    ran = set()
    for i, block in enumerate(_command_blocks()):  # each block in a fresh folder
        folder = tmp_path / f"block{i}"
        folder.mkdir()
        monkeypatch.chdir(folder)
        shutil.copy(preset, folder / "my.toml")  # "my.toml": a scenario file of the user's
        if all(argv[0] != "run" for argv in block) and any(
                a.startswith("results/") for argv in block for a in argv):
            block = [["run-main", "--out", "results"], *block]  # after `make run`
        for argv in block:
            if argv[0] in LONG:
                continue
            assert main(argv) == 0, (argv, capsys.readouterr().err)
            ran.add(argv[0])
    assert {"run", "run-main", "plot", "export", "report", "keys", "presets",
            "validate"} <= ran
    assert (tmp_path / "block0" / "results" / "paper-i" / "result.mat").is_file()
    assert any(tmp_path.glob("block*/runs/fast/result.nc"))


@pytest.mark.slow
def test_the_readme_python_snippet_runs_as_written(tmp_path):
    (block,) = _blocks(ROOT / "README.md", "python")
    proc = subprocess.run([sys.executable, "-c", block], cwd=tmp_path, capture_output=True,
                          text=True, timeout=900, check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (tmp_path / "results" / "uturn" / "result.nc").is_file()
    assert (tmp_path / "paper-i-60s.nc").is_file()
