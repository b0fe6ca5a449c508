# vector env: check obs in space, reward = sum of info terms, equal to single env; multi-thread shards
import numpy as np, gymnasium as gym, envs
from envs.vector import QuarterCarSemiActiveVectorEnv
from envs.semi_active import QuarterCarSemiActiveEnv
kw = dict(damper="quasi-static", episode_duration=0.5, road_classes="D", speed_range=(10,25), observe=("body_velocity",), preview=(1.0,), sensor_noise=0.01)
N=5
venv = QuarterCarSemiActiveVectorEnv(N, threads=3, **kw)
sync = gym.vector.SyncVectorEnv([lambda: QuarterCarSemiActiveEnv(**kw) for _ in range(N)], autoreset_mode=gym.vector.AutoresetMode.NEXT_STEP)
o1,_ = venv.reset(seed=3); o2,_ = sync.reset(seed=3)
print("reset eq", np.array_equal(o1,o2), venv.batch.threads, len(venv.batch.shards))
rng = np.random.default_rng(0)
bad=0
for t in range(120):
    a = rng.uniform(0,1,(N,1)).astype(np.float32)
    r1 = venv.step(a); r2 = sync.step(a)
    if not (np.array_equal(r1[0], r2[0]) and np.array_equal(r1[1], r2[1]) and np.array_equal(r1[2], r2[2]) and np.array_equal(r1[3], r2[3])):
        bad+=1
        if bad<3: print("diff at", t, np.abs(r1[0]-r2[0]).max(), r1[1]-r2[1], r1[3], r2[3])
    s = r1[4]["reward_comfort"]+r1[4]["reward_road_holding"]+r1[4]["reward_travel"]
    assert np.array_equal(s, r1[1]), (s, r1[1])
    assert venv.observation_space.contains(r1[0])
print("bad steps", bad)
