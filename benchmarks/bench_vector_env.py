"""Environment steps per second of the vector environment with a random agent.

Steps ``gymnasium.make_vec("mtbsim/Steer-v0", num_envs=N)`` (``mtbsim.gym_vector``:
one call advances the N plants on threads, the compiled loops release the GIL) with
uniformly random actions, resetting as Gymnasium's autoreset does, and prints
environment steps (controller periods of one plant) per wall-clock second, against
the single environment (``gymnasium.make``) stepped the same way, for the resolved
plant and the fast one (``cell_model="phase-averaged"``). ``--repeats`` rounds
alternate the two (the machine may be shared: its load drifts within minutes), and
each figure is the best of its rounds; the load average is printed with them.

    python benchmarks/bench_vector_env.py [--envs 8] [--seconds 10] [--threads 0]
        [--repeats 1] [--bursts 0]

``--bursts K`` measures only the two vector envs, both live in one process and stepped
in K alternating bursts within ``--seconds`` each (the fairest "same run" ratio on a
machine whose speed drifts).
"""

import argparse
import os
import statistics
import time

import gymnasium as gym

import mtbsim.gym  # noqa: F401  (registers the environments)


def single_rate(seconds: float, cell_model: str = "resolved") -> float:
    """Environment steps per second of one environment."""
    env = gym.make("mtbsim/Steer-v0", cell_model=cell_model)
    env.action_space.seed(0)
    env.reset(seed=0)
    env.step(env.action_space.sample())  # the compiled entry point
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        steps += 1
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def started_vector_env(envs: int, threads: int, cell_model: str):
    """A seeded vector env of ``envs`` environments, reset and stepped once (its
    compiled entry points loaded)."""
    vec = gym.make_vec("mtbsim/Steer-v0", num_envs=envs,
                       vectorization_mode="vector_entry_point", threads=threads,
                       cell_model=cell_model)
    vec.action_space.seed(0)
    vec.reset(seed=0)
    vec.step(vec.action_space.sample())
    return vec


def vector_rate(envs: int, seconds: float, threads: int, cell_model: str = "resolved",
                cpu: list | None = None) -> float:
    """Environment steps per second of ``envs`` environments in one vector env; appends
    the process's CPU time per environment step (µs, every thread) to ``cpu``."""
    vec = started_vector_env(envs, threads, cell_model)
    steps, start, cpu0 = 0, time.perf_counter(), time.process_time()
    while time.perf_counter() - start < seconds:
        vec.step(vec.action_space.sample())
        steps += envs
    rate = steps / (time.perf_counter() - start)
    if cpu is not None:
        cpu.append((time.process_time() - cpu0) / steps * 1e6)
    vec.close()
    return rate


def interleaved_rates(envs: int, seconds: float, threads: int, bursts: int) -> tuple:
    """Steps per second of the resolved and the fast vector env, both live in this
    process, stepped in ``bursts`` alternating bursts of ``seconds / bursts`` each (the
    machine's speed drifts within minutes: alternating every fraction of a second
    gives both the same machine); their totals and the median of the bursts' ratios."""
    models = ("resolved", "phase-averaged")
    vecs = {model: started_vector_env(envs, threads, model) for model in models}
    steps = {m: 0 for m in models}
    elapsed = {m: 0.0 for m in models}
    ratios = []
    for _ in range(bursts):
        rate = {}
        for model in models:
            vec, n, start = vecs[model], 0, time.perf_counter()
            while time.perf_counter() - start < seconds / bursts:
                vec.step(vec.action_space.sample())
                n += envs
            dt = time.perf_counter() - start
            steps[model] += n
            elapsed[model] += dt
            rate[model] = n / dt
        ratios.append(rate["phase-averaged"] / rate["resolved"])
    for vec in vecs.values():
        vec.close()
    totals = {m: steps[m] / elapsed[m] for m in models}
    return totals["resolved"], totals["phase-averaged"], statistics.median(ratios)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--envs", type=int, default=8)
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--threads", type=int, default=0, help="0: every core")
    p.add_argument("--repeats", type=int, default=1,
                   help="rounds alternating the plants (best of them)")
    p.add_argument("--bursts", type=int, default=0,
                   help="instead: the two vector envs alone, in this many alternating "
                        "bursts (within --seconds each)")
    a = p.parse_args()
    cores = len(os.sched_getaffinity(0))
    print(f"load average before: {os.getloadavg()[0]:.2f} ({cores} cores)")
    if a.bursts:
        resolved, fast, median = interleaved_rates(a.envs, a.seconds, a.threads, a.bursts)
        print(f"{a.envs} envs, {a.bursts} alternating bursts: resolved vector {resolved:.0f}"
              f" steps/s, fast vector {fast:.0f} steps/s, {fast / resolved:.2f}x (median of "
              f"the bursts' ratios {median:.2f}x)")
        print(f"load average after: {os.getloadavg()[0]:.2f}")
        return
    models = ("resolved", "phase-averaged")
    single = {m: 0.0 for m in models}
    rates = {m: 0.0 for m in models}
    cpu = {m: [] for m in models}
    for _ in range(a.repeats):
        for model in models:
            single[model] = max(single[model], single_rate(a.seconds, model))
            rates[model] = max(rates[model], vector_rate(a.envs, a.seconds, a.threads, model,
                                                         cpu[model]))
    for model in models:
        vector = rates[model]
        print(f"single environment, {model}: {single[model]:.0f} steps/s")
        print(f"vector environment, {model}, {a.envs} envs, threads={a.threads or cores}: "
              f"{vector:.0f} steps/s ({vector / single[model]:.2f}x the single environment),"
              f" CPU {min(cpu[model]):.0f} us per env step")
    print(f"fast vector / resolved vector: {rates['phase-averaged'] / rates['resolved']:.2f}x"
          f" (best of {a.repeats}); in CPU per env step "
          f"{min(cpu['resolved']) / min(cpu['phase-averaged']):.2f}x")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
