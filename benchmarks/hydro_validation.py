"""The table of docs/validation.md: rft, calibrated and reference side by side.

``python benchmarks/hydro_validation.py [scenario] [--tail-rate-for 25e-6]``: phase-averaged
free speed, spin, yaw rate, pitch rate and drift in height of the swimmer held flat at
several centre heights and in bulk (minutes: the reference solves ~30 poses per height).
"""

import argparse

from mtbsim.app.config.loading import load_scenario
from mtbsim.simulate.hydro_validation import phase_averaged

HEIGHTS = (0.45e-6, 0.62e-6, 1.0e-6, 2.0e-6, 5.0e-6, None)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("scenario", nargs="?", default="msr1-wall")
    parser.add_argument("--models", default="rft,calibrated,reference")
    parser.add_argument("--phases", type=int, default=12)
    args = parser.parse_args()
    sc = load_scenario(args.scenario)
    models = args.models.split(",")
    print(f"scenario {sc.name}, tail rate {sc.swimmer.tail_rate:.1f} rad/s, "
          f"resolution {sc.hydro.resolution}")
    print("| height (um) | model | speed (um/s) | spin (rad/s) | yaw (rad/s) | "
          "pitch (rad/s) | drift (um/s) |")
    print("|---|---|---|---|---|---|---|")
    for h in HEIGHTS:
        for m in models:
            u, spin, yaw, pitch, drift = phase_averaged(sc, h, m, args.phases)
            label = "bulk" if h is None else f"{h * 1e6:.2f}"
            print(f"| {label} | {m} | {u * 1e6:.2f} | {spin:.1f} | {yaw:.3f} | "
                  f"{pitch:.3f} | {drift * 1e6:.3f} |", flush=True)


if __name__ == "__main__":
    main()
