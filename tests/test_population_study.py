"""Studies over populations (issue 19): a study whose scenario has a ``[population]``
keeps the population's metrics, each row those of ``simulate_population`` of its
point, and writes the population's files per run on request."""

import pyarrow.parquet as pq

from mtbsim.app.config.loading import load_scenario
from mtbsim.app.run.population import simulate_population
from mtbsim.app.studies import run_study

OVERRIDES = {"simulation.duration": 0.2, "simulation.output_interval": 0.01,
             "noise.thermal": True,
             "field": {"kind": "uniform", "vectors": [[0.2e-3, 0.0, 0.0]]},
             "population": {"size": 4, "seed": 1, "radius": 3e-6,
                            "vary": {"initial.yaw": {"low": -1.5, "high": 1.5}}}}
METRICS = ["fraction_within_final", "spread_final_m", "alignment.mean_cos_final"]


def test_a_population_study_keeps_the_population_metrics(tmp_path, client):
    tree = {"scenario": "msr1-bulk", "metrics": METRICS, "overrides": OVERRIDES,
            "design": {"kind": "grid"},
            "inputs": {"swimmer.magnetic_moment": [0.3e-16, 3e-16]},
            "output": {"series": True}}
    res = run_study(tree, tmp_path, client=client, progress=False)
    runs = res.runs.sort_values("swimmer.magnetic_moment")
    assert (runs["status"] == "ok").all(), runs["error"].tolist()
    for _, row in runs.iterrows():
        m = simulate_population(load_scenario("msr1-bulk", **OVERRIDES, **{
            "swimmer.magnetic_moment": row["swimmer.magnetic_moment"]}), threads=1).metrics
        assert row["fraction_within_final"] == m["fraction_within_final"]
        assert row["spread_final_m"] == m["spread_final_m"]
        assert row["alignment.mean_cos_final"] == m["alignment"]["mean_cos_final"]
        tracks = pq.read_table(tmp_path / "runs" / row["run_id"] / "tracks.parquet")
        assert set(tracks.column("particle").to_pylist()) == set(range(4))
    # the larger moment aligns the cells better against the same thermal noise
    cos = runs["alignment.mean_cos_final"].to_numpy()
    assert cos[1] > cos[0]
