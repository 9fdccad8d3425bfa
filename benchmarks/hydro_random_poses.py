"""Reference velocities at random poses near the wall (tests/data/hydro_random_poses.npz).

The poses cover the calibrated table's whole range: the body's clearance log-uniform
over the table's clearance nodes, the pitch uniform over [-pi/2, pi/2], yaw, roll and
tail phase uniform. The reference (the regularized-Stokeslet solve extrapolated in its
resolution) is solved at each: ``python benchmarks/hydro_random_poses.py`` (about 10 min
on 2 cores). ``tests/test_hydro_calibrated.py`` compares the calibrated model with them
and re-solves two of them, so the file cannot drift from the reference it names.
"""

import argparse
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from mtbsim.app.config.loading import load_scenario
from mtbsim.physics.hydro.calibrated import GAP_NODES, lowest_offset
from mtbsim.physics.linalg import quat_to_matrix
from mtbsim.simulate.hydro_validation import model_velocity, reference_velocity
from mtbsim.simulate.orientation import quaternion_from_ypr

OUT = Path(__file__).resolve().parents[1] / "tests" / "data" / "hydro_random_poses.npz"
PRESET = "msr1-wall"


def random_poses(n, seed):
    """``(position, quaternion, phase)`` rows: clearance log-uniform over the table's
    nodes, pitch uniform over [-pi/2, pi/2], yaw, roll and phase uniform."""
    sc = load_scenario(PRESET)
    sw = sc.swimmer
    a, b = sw.head_semi_major, sw.head_semi_minor
    r_env = sw.helix_radius + sw.filament_radius
    rng = np.random.default_rng(seed)
    rows = []
    for _ in range(n):
        clearance = b * np.exp(rng.uniform(np.log(GAP_NODES[0]), np.log(GAP_NODES[-1])))
        pitch = rng.uniform(-np.pi / 2, np.pi / 2)
        yaw, roll, phase = rng.uniform(-np.pi, np.pi, 3)
        height = clearance + lowest_offset(np.sin(pitch), np.cos(pitch), a, b, r_env,
                                           a + sw.tail_length)
        rows.append((np.array([0.0, 0.0, sc.wall.height + height]),
                     quaternion_from_ypr(yaw, pitch, roll), phase, clearance, pitch))
    return rows


def _solve(row):
    sc = load_scenario(PRESET)
    return reference_velocity(sc, row[0], row[1], row[2])


def observables(v, q):
    """Speed along the body axis, the axis's turning rates (horizontal: yaw times
    cos(pitch); vertical: pitch), and the drift in height."""
    R = np.empty((3, 3))
    quat_to_matrix(q, R)
    e = R[:, 0]
    de = np.cross(v[3:], e)
    horiz = np.array([-e[1], e[0], 0.0])
    horiz /= np.linalg.norm(horiz)
    return np.array([v[:3] @ e, de @ horiz, de @ np.cross(e, horiz), v[2]])


def report():
    """The table of docs/validation.md: calibrated against the stored reference."""
    with np.load(OUT) as d:
        data = {k: d[k] for k in d.files}
    sc = load_scenario(str(data["preset"]))
    ref = np.array([observables(v, q) for v, q in zip(data["velocity"], data["quaternion"],
                                                         strict=True)])
    cal = np.array([observables(model_velocity(sc, p, q, float(ph), "calibrated"), q)
                    for p, q, ph in zip(data["position"], data["quaternion"], data["phase"],
                                        strict=True)])
    floors = (0.0, 0.1, 0.1, 0.2e-6)
    tols = (0.02, 0.10, 0.10, 0.10)
    names = ("speed", "horizontal turn", "pitch rate", "drift")
    b = sc.swimmer.head_semi_minor
    bands = [("all", np.ones(len(ref), bool)),
             ("clearance < b", data["clearance"] < b),
             ("clearance >= b", data["clearance"] >= b),
             ("abs(pitch) < 0.2", np.abs(data["pitch"]) < 0.2),
             ("abs(pitch) >= 0.2", np.abs(data["pitch"]) >= 0.2)]
    print(f"{len(ref)} random poses, preset {data['preset']}")
    print("| poses | n | " + " | ".join(f"{n}: median / max rel. error" for n in names)
          + " | within tolerance |")
    print("|---" * 7 + "|")
    for label, mask in bands:
        cells = []
        ok = np.ones(mask.sum(), bool)
        for k in range(4):
            err = np.abs(cal[mask, k] - ref[mask, k])
            rel = err / np.maximum(np.abs(ref[mask, k]), 1e-300)
            cells.append(f"{100 * np.median(rel):.2g} % / {100 * rel.max():.2g} %")
            ok &= err <= np.maximum(tols[k] * np.abs(ref[mask, k]), floors[k])
        print(f"| {label} | {mask.sum()} | " + " | ".join(cells) + f" | {ok.sum()} |")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-n", type=int, default=120)
    parser.add_argument("--seed", type=int, default=20261218)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--report", action="store_true",
                        help="compare the calibrated model with the stored poses")
    args = parser.parse_args()
    if args.report:
        report()
        return
    rows = random_poses(args.n, args.seed)
    with ProcessPoolExecutor(args.workers) as pool:
        v = np.array(list(pool.map(_solve, rows)))
    OUT.parent.mkdir(parents=True, exist_ok=True)
    np.savez(OUT, position=np.array([r[0] for r in rows]),
             quaternion=np.array([r[1] for r in rows]), phase=np.array([r[2] for r in rows]),
             clearance=np.array([r[3] for r in rows]), pitch=np.array([r[4] for r in rows]),
             velocity=v, seed=args.seed, preset=PRESET)
    print(f"wrote {OUT} ({args.n} poses)")


if __name__ == "__main__":
    main()
