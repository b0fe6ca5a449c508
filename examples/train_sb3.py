"""Train a reinforcement-learning agent on the semi-active env and compare it to the classic laws.

Needs the optional extra: ``pip install '.[rl]'`` (stable-baselines3 with CPU torch).

Usage::

    python examples/train_sb3.py [--steps 30000] [--out results/rl]

The agent (SAC, stable-baselines3) sees the same signals as the classic laws (the default
sensors plus body and wheel velocity), normalised by running statistics, and is trained on
episodes of random ISO 8608 class B-D roads at 36-90 km/h. It is then judged with the very
code of ``qcar control`` (:func:`studies.control.run_control`) against skyhook, SH-ADD and the
passive valve family, on roads it never saw (other seeds); the table and files go to --out.
A short budget gives a policy between the passive settings and the classic laws; it is an
example of the workflow, not a tuned result.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from damper import preset, tabulate_force_map
from envs.controllers import SHADD, Controller, Passive, Skyhook, SkyhookContinuous
from envs.semi_active import QuarterCarSemiActiveEnv
from envs.vehicle import vehicle_preset
from studies.control import OBSERVE, ControlWriter, default_cases, run_control


class LearnedPolicy(Controller):
    """A trained stable-baselines3 model as a controller of the comparison."""

    name = "SAC (learned)"

    def __init__(self, model, normalizer) -> None:
        self.model, self.normalizer = model, normalizer
        self.needs = OBSERVE

    def policy(self, observation_names):
        super().policy(observation_names)  # checks the signals it was trained on are there

        def act(observation: np.ndarray) -> np.ndarray:
            obs = self.normalizer.normalize_obs(observation[None, :])
            action, _ = self.model.predict(obs, deterministic=True)
            return np.clip(action[0], 0.0, 1.0).astype(np.float32)

        return act


def train(steps: int, seed: int = 0):
    """SAC on the env for ``steps`` environment steps; returns (model, observation normaliser)."""
    from stable_baselines3 import SAC
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    def make():
        return QuarterCarSemiActiveEnv(road_classes=("B", "C", "D"), speed_range=(10.0, 25.0), observe=OBSERVE)

    venv = VecNormalize(DummyVecEnv([make]), norm_obs=True, norm_reward=False)
    venv.seed(seed)
    model = SAC("MlpPolicy", venv, learning_starts=1000, batch_size=256, seed=seed, verbose=0,
                policy_kwargs={"net_arch": [64, 64]})
    model.learn(total_timesteps=steps)
    venv.training = False
    return model, venv


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=30_000, help="training budget [env steps, 100 Hz]")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--duration", type=float, default=20.0, help="evaluation episode length [s]")
    parser.add_argument("--out", type=Path, default=Path("results/rl"))
    args = parser.parse_args()
    if args.steps < 1:
        parser.error(f"--steps {args.steps}: must be >= 1")
    start = time.perf_counter()
    model, normalizer = train(args.steps, args.seed)
    print(f"trained SAC for {args.steps} steps in {time.perf_counter() - start:.0f} s")
    vehicle, fmap = vehicle_preset(), tabulate_force_map(preset())
    c_sky = 2.0 * math.sqrt(vehicle.suspension.spring_rate * vehicle.masses.sprung)
    controllers = [Passive(1.0, "passive soft"), Passive(0.5, "passive medium"), Passive(0.0, "passive hard"),
                   Skyhook(fmap), SkyhookContinuous(fmap, c_sky), SHADD(fmap, 2.0 * math.pi * 2.0),
                   LearnedPolicy(model, normalizer)]
    cases = default_cases(("B", "C", "D"), (50.0, 90.0), args.duration, seed=args.seed + 500)  # unseen roads
    writer = ControlWriter(args.out)
    result = run_control(cases=cases, controllers=controllers, transmissibility_duration=30.0, on_row=writer.add,
                         on_transmissibility=writer.transmissibility)
    writer.finish(result, {"training_steps": args.steps, "seed": args.seed})
    names = [c.name for c in controllers]
    print(f"{'controller':>20} {'mean a_w':>9} {'mean DLC':>9}   (random-road cases, unseen seeds)")
    for name in names:
        mine = [r for r in result.rows if r["controller"] == name and r["event"] == ""]
        print(f"{name:>20} {np.mean([r['a_w_m_s2'] for r in mine]):9.3f} {np.mean([r['dlc'] for r in mine]):9.3f}")
    print(f"files in {args.out}")


if __name__ == "__main__":
    main()
