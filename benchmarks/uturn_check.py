"""The U-turn time and rotational diffusion of populations against theory, by step
(docs/validation.md, "Populations").

Prints, for the swimmer steps given (default 0.25, 0.1 and 0.05 ms):

- the U-turn times of full-size MSR-1 cells after a 2 mT reversal (``population-uturn``,
  16 cells, swimming and not) against ``tau = f_r/(m B) ln(2 m B / k_B T)`` per cell;
- the same for 64 non-swimming cells a third of MSR-1's size (the statistical test's
  population, ``tests/test_population.py``; they diffuse 27 times as fast);
- the free rotational diffusion of 128 such cells, ``<e(t).e(0)>`` against
  ``exp(-2 k_B T t / f_r)``;

and the reference for a rigid axisymmetric dipole with the same ``f_r`` (the
formula's model, no flagellum): the overdamped Langevin equation on the sphere by
small steps, for ``m B / k_B T`` = 30, 100, 200 (its U-turn times are 0.92-0.95 tau
at the median, 0.97-0.98 tau in the mean: the formula's log holds for the mean).

    python benchmarks/uturn_check.py [--dt 0.25e-3 0.1e-3 0.05e-3] [--skip-full]
"""

import argparse

import numpy as np

from mtbsim.app.config.loading import build_scenario, load_scenario
from mtbsim.app.run.population import _setup, rotational_friction, simulate_population
from mtbsim.physics.brownian import BOLTZMANN

BULK = {"swimmer": {"species": "msr1"}, "wall": {"enabled": False},
        "initial": {"position": [0.0, 0.0, 50e-6]}}
SMALL = {"size_factor": {"low": 0.299, "high": 0.301}}
REVERSAL = {"kind": "uniform", "times": [0.0, 0.3],
            "vectors": [[2e-3, 0.0, 0.0], [-2e-3, 0.0, 0.0]]}


def _small(n, vary, dt, **tables):
    tree = {**BULK, "population": {"size": n, "seed": 3, "vary": {**SMALL, **vary}},
            "noise": {"thermal": True}, "swimmer": {"species": "msr1", "tail_rate": 0.0},
            **tables}
    tree["simulation"] = {**tables.get("simulation", {}), "dt": dt}
    return build_scenario(tree)


def _ratio(r) -> str:
    ratio = r.cell_metrics["uturn_time_s"] / r.cell_metrics["uturn_time_predicted_s"]
    ok = np.isfinite(ratio)
    return (f"U-turn / tau: median {np.median(ratio[ok]):.3f}, mean {ratio[ok].mean():.3f} "
            f"+- {ratio[ok].std() / np.sqrt(ok.sum()):.3f} ({ok.sum()} of {len(ratio)} "
            "turned)")


def rigid_dipole(x: float, n: int = 4000, h: float = 2e-3, seed: int = 0):
    """Median and mean U-turn time (units of tau) of a rigid dipole, ``x = m B / kT``;
    time in units of ``f_r / (m B)``, equilibrated 3 units before the reversal."""
    rng = np.random.default_rng(seed)
    e = np.tile([1.0, 0.0, 0.0], (n, 1))

    def step(e, b):
        drift = np.cross(np.cross(e, b), e)
        kick = np.cross(rng.normal(size=e.shape) * np.sqrt(2.0 / x * h), e)
        e = e + drift * h + kick
        return e / np.linalg.norm(e, axis=1, keepdims=True)

    for _ in range(int(3 / h)):
        e = step(e, np.array([1.0, 0.0, 0.0]))
    t, hit = 0.0, np.full(n, np.nan)
    while np.isnan(hit).any() and t < 20.0:
        before = e[:, 0].copy()
        e = step(e, np.array([-1.0, 0.0, 0.0]))
        t += h
        new = np.isnan(hit) & (e[:, 0] < 0.0)
        hit[new] = t - h * (-e[new, 0]) / (before[new] - e[new, 0])
    ut = 2.0 * hit / np.log(2.0 * x)
    return np.median(ut), ut.mean()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--dt", type=float, nargs="+", default=[0.25e-3, 0.1e-3, 0.05e-3])
    p.add_argument("--skip-full", action="store_true", help="skip the full-size cells")
    a = p.parse_args()
    for x in (30.0, 100.0, 200.0):
        med, mean = rigid_dipole(x)
        print(f"rigid dipole, mB/kT = {x:g}: U-turn / tau median {med:.3f}, mean {mean:.3f}")
    for dt in a.dt:
        ms = f"dt {dt * 1e3:g} ms"
        if not a.skip_full:
            for label, extra in (("non-swimming", {"swimmer.tail_rate": 0.0}),
                                 ("swimming", {})):
                s = load_scenario("population-uturn", **{
                    "population.size": 16, "simulation.dt": dt,
                    "simulation.output_interval": 0.005, **extra})
                print(f"{ms}, full size, {label}: {_ratio(simulate_population(s))}")
        vary = {"swimmer.magnetic_moment": {"distribution": "loguniform", "low": 0.7e-16,
                                            "high": 4.0e-16}}
        s = _small(64, vary, dt, field=REVERSAL,
                   simulation={"duration": 0.8, "output_interval": 0.002})
        print(f"{ms}, size 0.3, non-swimming: {_ratio(simulate_population(s))}")
        s = _small(128, {"initial.yaw": {"low": -np.pi, "high": np.pi}}, dt,
                   field={"kind": "uniform", "vectors": [[0.0, 0.0, 0.0]]},
                   simulation={"duration": 0.1, "output_interval": 0.01})
        r = simulate_population(s)
        f_r = rotational_friction(_setup(s)[0]) * np.mean(r.cells.size ** 3)
        kT = BOLTZMANN * s.fluid.temperature
        c = np.einsum("crk,ck->cr", r.axis, r.axis[:, 0])
        for t, k in ((0.05, 5), (0.1, 10)):
            print(f"{ms}, size 0.3, free rotation: <e(t).e(0)> at {t} s "
                  f"{c[:, k].mean():.3f} +- {c[:, k].std() / np.sqrt(len(c)):.3f} "
                  f"(exp(-2 kT t / f_r) = {np.exp(-2.0 * kT * t / f_r):.3f})")


if __name__ == "__main__":
    main()
