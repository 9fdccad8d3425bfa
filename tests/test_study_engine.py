"""The study engine on a real 2-worker dask LocalCluster: rows equal serial runs,
resume, a killed worker, failed runs, and the Sobol machinery on Ishigami."""

import functools
import logging
import math
import os
import signal
import time

import numpy as np
import pyarrow.parquet as pq
import pytest

import mtbsim
from mtbsim.app.cli.main import main
from mtbsim.app.studies import read_runs, run_study
from mtbsim.app.studies.store import RunStore
from mtbsim.simulate.runs import SimulationError

STUDY = """\
scenario = "paper-i"
metrics = ["heading_error_rms_rad", "electrical_energy_J", "position_error_max_m"]
[overrides]
"simulation.duration" = 0.005
[design]
kind = "grid"
[inputs]
"control.gains.K_p31" = [5.0, 10.0, 20.0]
"initial.position[2]" = ["0.62 um", "0.8 um"]
"""


@pytest.fixture
def study_file(tmp_path):
    path = tmp_path / "grid.toml"
    path.write_text(STUDY)
    return path


def test_a_six_run_study_on_two_workers_equals_serial_runs(study_file, tmp_path):
    out = tmp_path / "out"
    assert main(["study", str(study_file), "--out", str(out), "--workers", "2",
                 "--no-progress"]) == 0
    runs = read_runs(out)
    assert len(runs) == 6 and runs["run_id"].is_unique
    assert (runs["status"] == "ok").all()
    assert runs["worker"].nunique() == 2  # both workers ran
    for _, row in runs.iterrows():
        k, z = row["control.gains.K_p31"], row["initial.position[2]"]
        assert z in (0.62e-6, 0.8e-6)  # stored in SI
        scenario = mtbsim.load_scenario("paper-i", **{
            "simulation.duration": 0.005, "control.gains.K_p31": k,
            "initial.position": ["0 um", "0 um", z]})
        metrics = mtbsim.simulate(scenario).metrics
        assert row["heading_error_rms_rad"] == metrics["heading_error_rms_rad"]
        assert row["electrical_energy_J"] == metrics["electrical_energy_J"]
        assert row["position_error_max_m.x"] == metrics["position_error_max_m"]["x"]
        assert row["wall_time_s"] > 0
    assert RunStore(out).units()["initial.position[2]"] == "m"


def test_a_finished_study_reruns_nothing_and_a_half_finished_one_only_the_missing(
        study_file, tmp_path, client):
    out = tmp_path / "out"
    first = run_study(study_file, out, client=client, progress=False)
    assert first.executed == 6
    parts = RunStore(out).parts()
    again = run_study(study_file, out, client=client, progress=False)
    assert again.executed == 0
    assert RunStore(out).parts() == parts
    # interrupted after three runs: keep three rows
    store = RunStore(out)
    kept = store.read().iloc[[0, 2, 5]]
    for part in store.parts():
        part.unlink()
    store.append(kept.to_dict("records"), {})
    resumed = run_study(study_file, out, client=client, progress=False)
    assert resumed.executed == 3
    runs = read_runs(out)
    assert len(runs) == 6 and runs["run_id"].is_unique
    assert set(runs["run_id"]) == set(first.runs["run_id"])
    kept_now = runs.set_index("run_id").loc[kept["run_id"], "wall_time_s"]
    assert list(kept_now) == list(kept["wall_time_s"])  # not run again


def _square_then_die(point, marker):
    """x^2, slowly; the first evaluation of x = 5 kills its worker process."""
    time.sleep(0.05)
    if point["x"] == 5.0 and not os.path.exists(marker):
        open(marker, "w").close()
        os.kill(os.getpid(), signal.SIGKILL)
    return {"y": point["x"] ** 2}


def test_a_killed_worker_still_gives_every_row_exactly_once(tmp_path, client):
    marker = tmp_path / "killed"
    tree = {"metrics": ["y"], "design": {"kind": "grid"},
            "inputs": {"x": [float(i) for i in range(12)]}}
    res = run_study(tree, tmp_path / "out", client=client, progress=False,
                    evaluate=functools.partial(_square_then_die, marker=str(marker)))
    assert marker.exists()  # a worker died in the middle
    raw = pq.read_table(tmp_path / "out" / "runs.parquet").to_pandas()
    assert len(raw) == 12 and raw["run_id"].is_unique
    assert (raw["status"] == "ok").all()
    assert sorted(raw["x"]) == [float(i) for i in range(12)]
    assert (raw["y"] == raw["x"] ** 2).all()
    assert res.executed == 12


def _fails_at_one(point):
    if point["x"] == 1.0:
        raise SimulationError("the swimmer's state became non-finite")
    return {"y": point["x"]}


def test_a_failed_run_is_recorded_once_with_its_message(tmp_path, client):
    tree = {"metrics": ["y"], "design": {"kind": "grid"}, "inputs": {"x": [0.0, 1.0, 2.0]}}
    res = run_study(tree, tmp_path, client=client, progress=False, evaluate=_fails_at_one)
    failed = res.runs[res.runs["status"] == "failed"]
    assert list(failed["x"]) == [1.0]
    assert "non-finite" in failed["error"].iloc[0]
    assert math.isnan(failed["y"].iloc[0])
    again = run_study(tree, tmp_path, client=client, progress=False, evaluate=_fails_at_one)
    assert again.executed == 0 and len(read_runs(tmp_path)) == 3


def _ishigami(point, a=7.0, b=0.1):
    x1, x2, x3 = point["x1"], point["x2"], point["x3"]
    return {"y": math.sin(x1) + a * math.sin(x2) ** 2 + b * x3 ** 4 * math.sin(x1)}


def ishigami_indices(a=7.0, b=0.1):
    """Analytic first- and total-order indices of the Ishigami function."""
    v1 = 0.5 * (1 + b * math.pi ** 4 / 5) ** 2
    v2 = a * a / 8
    v13 = b * b * math.pi ** 8 * (1 / 18 - 1 / 50)
    var = v1 + v2 + v13
    return {"x1": (v1 / var, (v1 + v13) / var), "x2": (v2 / var, v2 / var),
            "x3": (0.0, v13 / var)}


def test_sobol_on_ishigami_reproduces_the_analytic_indices(tmp_path, client):
    box = {"low": -math.pi, "high": math.pi}
    tree = {"metrics": ["y"], "design": {"kind": "sobol", "samples": 1024, "seed": 1},
            "inputs": {"x1": box, "x2": box, "x3": box}, "run": {"batch": 1024}}
    res = run_study(tree, tmp_path, client=client, progress=False, evaluate=_ishigami)
    assert len(res.runs) == 1024 * 5
    indices = res.analysis["sobol"]["y"]
    for name, (s1, st) in ishigami_indices().items():
        got = indices[name]
        assert abs(got["S1"] - s1) <= got["S1_conf"], (name, got, s1)
        assert abs(got["ST"] - st) <= got["ST_conf"], (name, got, st)
        assert got["S1_conf"] < 0.1 and got["ST_conf"] < 0.1
    assert (tmp_path / "sobol.csv").is_file() and (tmp_path / "sobol.png").is_file()


def _linear(point):
    return {"y": 10.0 * point["a"] + point["b"]}


def test_morris_ranks_the_inputs_and_monte_carlo_gives_probabilities(tmp_path, client):
    tree = {"metrics": ["y"], "design": {"kind": "morris", "samples": 10, "levels": 4},
            "inputs": {"a": {"low": 0.0, "high": 1.0}, "b": {"low": 0.0, "high": 1.0}}}
    res = run_study(tree, tmp_path / "morris", client=client, progress=False,
                    evaluate=_linear)
    m = res.analysis["morris"]["y"]
    assert m["a"]["mu_star"] == pytest.approx(10.0) and m["b"]["mu_star"] == pytest.approx(1.0)
    tree = {"metrics": ["y"], "design": {"kind": "lhs", "samples": 400, "seed": 2},
            "inputs": {"a": {"distribution": "normal", "mean": 0.0, "std": 0.1},
                       "b": {"low": -1.0, "high": 1.0}},
            "uncertainty": {"y": {"below": 0.0}}, "run": {"batch": 100}}
    res = run_study(tree, tmp_path / "mc", client=client, progress=False, evaluate=_linear)
    stats = res.analysis["uncertainty"]["y"]
    # y = 10 a + b is symmetric about 0
    assert abs(stats["threshold"]["probability"] - 0.5) < 0.07
    lo, hi = stats["threshold"]["interval_95"]
    assert lo < 0.5 < hi
    assert stats["quantiles"]["0.5"] == pytest.approx(0.0, abs=0.1)
    assert np.isfinite(stats["std"]) and (tmp_path / "mc" / "ecdf.png").is_file()


TUNE = {
    "name": "tiny-tune", "scenario": "paper-i",
    "overrides": {"simulation.duration": 0.005},
    "inputs": {"control.gains.K_p31": {"distribution": "loguniform", "low": 0.1,
                                       "high": 100.0},
               "control.gains.K_px": {"distribution": "loguniform", "low": 10.0,
                                      "high": 1e5}},
    "tune": {"trials": 5, "population": 4, "references": ["paper-i", "paper-ii"]},
}


def test_tuning_resumes_and_a_chosen_set_resimulates_to_its_objectives(tmp_path, client):
    import optuna

    from mtbsim.app.studies import parse_study
    from mtbsim.app.studies.tuning import run_tuning, write_chosen

    first = run_tuning(TUNE, tmp_path, client=client, progress=False)
    assert first.executed == 5
    more = run_tuning(TUNE, tmp_path, client=client, progress=False, trials=7)
    assert more.executed == 2
    stored = optuna.load_study(study_name="tiny-tune",
                               storage=f"sqlite:///{tmp_path / 'tune.db'}")
    trials = stored.get_trials(states=(optuna.trial.TrialState.COMPLETE,))
    assert len(trials) == 7
    # the search starts from the references' gains
    assert trials[0].params["control.gains.K_p31"] == 15.9256
    assert len(read_runs(tmp_path)) == 7
    assert set(first.references) == {"paper-i", "paper-ii"}
    assert (tmp_path / "pareto.png").is_file()
    front_csv = (tmp_path / "front.csv").read_text().splitlines()
    assert len(front_csv) == len(more.front) + 1
    assert "heading_error_rms_rad [rad]" in front_csv[0]
    member = more.front[0]
    path = write_chosen(parse_study(TUNE), member, tmp_path / "chosen", "test")
    metrics = mtbsim.simulate(mtbsim.load_scenario(path)).metrics
    assert [metrics["heading_error_rms_rad"], metrics["electrical_energy_J"]] == \
        member["values"]


def test_choose_takes_the_member_with_the_largest_worst_case_gain():
    from mtbsim.app.studies.tuning import choose, dominates

    front = [{"values": [1.0, 9.0]}, {"values": [2.0, 2.0]}, {"values": [9.0, 1.0]}]
    assert choose(front, [10.0, 10.0]) == front[1]
    assert choose(front, [1.5, 1.5]) is None
    assert dominates([1.0, 1.0], [1.0, 2.0]) and not dominates([1.0, 2.0], [1.0, 2.0])


def test_run_study_is_exported():
    assert mtbsim.run_study is run_study


def test_per_run_results_on_request(tmp_path, client):
    tree = {"scenario": "paper-i", "metrics": ["heading_error_rms_rad"],
            "overrides": {"simulation.duration": 0.005}, "design": {"kind": "grid"},
            "inputs": {"control.gains.K_p31": [5.0]}, "output": {"series": True}}
    res = run_study(tree, tmp_path, client=client, progress=False)
    run_dir = tmp_path / "runs" / res.runs["run_id"].iloc[0]
    loaded = mtbsim.Result.load(run_dir)
    assert loaded.metrics["heading_error_rms_rad"] == res.runs["heading_error_rms_rad"].iloc[0]
    assert "swimmer_yaw" in loaded.dataset


def test_the_cli_runs_a_study_on_an_existing_scheduler(study_file, tmp_path, client):
    out = tmp_path / "out"
    assert main(["study", str(study_file), "--out", str(out), "--no-progress",
                 "--scheduler", client.scheduler.address]) == 0
    runs = read_runs(out)
    assert len(runs) == 6 and (runs["status"] == "ok").all()
    # the cluster's own workers ran them
    pids = {int(w.split(":")[-1]) for w in runs["worker"]}
    assert pids <= set(client.run(os.getpid).values())


def _slow_identity(point):
    time.sleep(0.3)
    return {"y": point["x"]}


def test_an_interrupted_study_keeps_its_finished_rows_and_resumes(tmp_path, client):
    import _thread
    import threading

    out = tmp_path / "out"
    tree = {"metrics": ["y"], "design": {"kind": "grid"},
            "inputs": {"x": [float(i) for i in range(40)]}}

    def interrupt_after_the_first_part():
        deadline = time.monotonic() + 60
        while not RunStore(out).parts() and time.monotonic() < deadline:
            time.sleep(0.05)
        _thread.interrupt_main()

    watcher = threading.Thread(target=interrupt_after_the_first_part, daemon=True)
    # as from a terminal, also where the suite was started in the background (SIGINT
    # then inherited as ignored, and interrupt_main does nothing)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    watcher.start()
    with pytest.raises(KeyboardInterrupt):
        run_study(tree, out, client=client, progress=False, evaluate=_slow_identity)
    watcher.join()
    signal.signal(signal.SIGINT, previous)
    kept = read_runs(out)
    assert 0 < len(kept) < 40 and kept["run_id"].is_unique
    res = run_study(tree, out, client=client, progress=False, evaluate=_slow_identity)
    assert res.executed == 40 - len(kept)
    assert sorted(read_runs(out)["y"]) == [float(i) for i in range(40)]


def _always_die(point):
    os.kill(os.getpid(), signal.SIGKILL)


def test_a_task_that_kills_every_worker_it_meets_is_recorded_failed(tmp_path):
    import dask
    from dask.distributed import Client, LocalCluster

    tree = {"metrics": ["y"], "design": {"kind": "grid"}, "inputs": {"x": [1.0]}}
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), \
            LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                         dashboard_address=":0", silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as c:
        res = run_study(tree, tmp_path, client=c, progress=False, evaluate=_always_die)
    row = res.runs.iloc[0]
    assert row["status"] == "failed" and "KilledWorker" in row["error"]
    assert len(read_runs(tmp_path)) == 1


def test_ecdf_panels_are_titled_in_words_with_display_units(tmp_path, monkeypatch):
    """Issue 21: every ECDF panel was titled "12 runs" and labelled with the raw metric
    key in SI (metres for micrometre errors)."""
    import pandas as pd

    from mtbsim.app.studies import analysis
    from mtbsim.app.studies.spec import parse_study

    study = parse_study({"name": "mc-demo", "metrics": ["a", "b"],
                         "design": {"kind": "random", "samples": 8},
                         "inputs": {"a": {"low": 0.0, "high": 1.0}},
                         "uncertainty": {"position_error_max_m": {"below": "2 um"}}},
                        with_scenario=False)
    rng = np.random.default_rng(0)
    runs = pd.DataFrame({"status": ["ok"] * 7 + ["failed"],
                         "position_error_max_m": rng.uniform(1e-6, 3e-6, 8),
                         "heading_error_rms_rad": rng.uniform(0.01, 0.05, 8)})
    stats = analysis.uncertainty(study, runs, ["position_error_max_m",
                                               "heading_error_rms_rad"])
    figures = []
    monkeypatch.setattr(analysis, "_save", lambda fig, path: figures.append(fig) or path)
    analysis.ecdf_figure(study, runs, stats, tmp_path / "ecdf.png")
    (fig,) = figures
    axes = [ax for ax in fig.axes if ax.get_visible()]
    assert [ax.get_title() for ax in axes] == ["position error max", "heading error rms"]
    assert [ax.get_xlabel() for ax in axes] == ["position error max (µm)",
                                                "heading error rms (deg)"]
    assert fig.get_suptitle() == "mc-demo: 7 finished runs, 1 failed (not shown)"
    line_x = axes[0].lines[0].get_xdata()
    assert 1.0 <= np.min(line_x) and np.max(line_x) <= 3.0  # in µm, not m
    (threshold,) = [ln for ln in axes[0].lines[1:]]
    assert threshold.get_xdata()[0] == pytest.approx(2.0)
    assert "below 2 µm" in axes[0].get_legend().get_texts()[0].get_text()


def _log_in_worker(message):
    logging.getLogger("distributed.worker").error(message)
    time.sleep(0.2)  # the handler has written before the answer goes back


def test_an_own_cluster_mutes_its_workers_before_it_closes(monkeypatch, capfd):
    """Regression (CI, 2026-12-24): after Ctrl-C on a study, a worker whose heartbeat met
    the closed scheduler logged a 30-line traceback at ERROR on the terminal. The workers
    of an own cluster are muted on the way out, before the cluster closes."""
    from mtbsim.app.studies import engine

    mute = engine._mute_workers
    calls = []

    def recorded(c, **kw):
        calls.append(c.run(_log_in_worker, "before muting"))
        mute(c, **kw)
        c.run(_log_in_worker, "after muting")

    monkeypatch.setattr(engine, "_mute_workers", recorded)
    with engine.dask_client(workers=1) as c:
        c.run(_log_in_worker, "a worker's error")
        assert "a worker's error" in capfd.readouterr().err  # shown while the study runs
        assert calls == []
    err = capfd.readouterr().err
    assert len(calls) == 1 and "before muting" in err and "after muting" not in err
