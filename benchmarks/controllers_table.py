"""The table of docs/controllers.md: the example controllers and an agent, measured.

Run from the repository root: ``python benchmarks/controllers_table.py`` (4 s runs;
the Python cascade at 20 kHz takes about 20 s).
"""

import sys
import time
from pathlib import Path

import gymnasium as gym

import mtbsim
import mtbsim.gym

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples"))
from yaw_pd import YawPD  # noqa: E402


def row(name, m, wall):
    pos = max(m["position_error_max_m"].values())
    print(f"| {name} | {m['heading_error_rms_rad']:.3g} | {m['heading_error_max_rad']:.3g} "
          f"| {pos:.3g} | {m['electrical_energy_J']:.3g} | {m.get('clipped_commands', 0)} "
          f"| {wall:.2f} |")


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t


def episode(env, policy, seed=0):
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    total, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, _ = env.step(policy(obs))
        total += reward
        done = terminated or truncated
    return env.unwrapped.plant.metrics(), total


def main():
    print("| controller | heading rms, rad | heading max, rad | position max, m "
          "| energy, J | clipped | wall, s |")
    print("|---|---|---|---|---|---|---|")
    r, w = timed(lambda: mtbsim.simulate(mtbsim.load_scenario("paper-i")))
    row("paper-i, compiled (dt 250 us)", r.metrics, w)
    r, w = timed(lambda: mtbsim.simulate(
        mtbsim.load_scenario("paper-i", **{"simulation.dt": 5e-5})))
    row("paper-i, compiled, dt 50 us", r.metrics, w)
    sc = mtbsim.load_scenario(ROOT / "examples" / "paper-i-python.toml")
    r, w = timed(lambda: mtbsim.simulate(sc))
    row("examples/paper-i-python.toml: Python cascade, drive level, 20 kHz", r.metrics, w)
    for kp, kd in ((1.0, 0.0), (2.0, 0.05)):
        sc = mtbsim.load_scenario("paper-i", **{"control.kind": "python",
                                                "control.period": 0.01})
        r, w = timed(lambda: mtbsim.simulate(sc, controller=YawPD(sc, K_p=kp, K_d=kd)))  # noqa: B023
        row(f"examples/yaw_pd.py K_p = {kp}, K_d = {kd}: magnet level, 100 Hz", r.metrics, w)
    env = gym.make("mtbsim/Steer-v0")
    (m, ret), w = timed(lambda: episode(env, lambda obs: env.action_space.sample()))
    row(f"random agent on Steer-v0, seed 0 (return {ret:.3g})", m, w)
    (m, ret), w = timed(lambda: episode(env, lambda obs: [obs[0]]))
    row(f"Steer-v0, action = observed heading error (return {ret:.3g})", m, w)


if __name__ == "__main__":
    main()
