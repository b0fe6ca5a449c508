"""The env under stable-baselines3 (optional extra ``[rl]``): skipped when it is not installed."""

import importlib.util
import sys
from pathlib import Path

import pytest

sb3 = pytest.importorskip("stable_baselines3", reason="the [rl] extra (stable-baselines3) is not installed")


# the action is the valve command in [0, 1] by design (issue 5); SB3 only recommends [-1, 1]
# and rescales any Box itself
@pytest.mark.filterwarnings("ignore:We recommend you to use a symmetric")
def test_stable_baselines3_env_checker_passes():
    from stable_baselines3.common.env_checker import check_env

    from envs.semi_active import QuarterCarSemiActiveEnv

    check_env(QuarterCarSemiActiveEnv(episode_duration=2.0), warn=True)


def test_the_example_trains_and_is_judged_by_the_comparison_code(tmp_path):
    path = Path(__file__).resolve().parents[1] / "examples" / "train_sb3.py"
    spec = importlib.util.spec_from_file_location("train_sb3", path)
    example = importlib.util.module_from_spec(spec)
    sys.modules["train_sb3"] = example
    spec.loader.exec_module(example)
    model, normalizer = example.train(steps=300)  # a smoke budget: the loop, not the learning
    from studies.control import ControlCase, run_control

    policy = example.LearnedPolicy(model, normalizer)
    result = run_control(cases=[ControlCase("c", 15.0, 3.0, 1, "C")], controllers=[policy],
                         transmissibility_duration=0.0)
    (row,) = result.rows
    assert row["controller"] == "SAC (learned)" and 0.0 <= row["mean_command"] <= 1.0
