"""The directional ant task the expert trains on, and the expert's view of an AntMaze state.

`online-ant-xy-v0` in OGBench's terms: `online-ant-v0` (the ant without its xy in the observation) wrapped in
`GymXYWrapper`: reward = commanded unit direction . change in xy, direction resampled every 100 steps, the
direction appended to the observation (27 + 2 = 29 dims).
"""

import gymnasium
import jax
import numpy as np

ANT_DIRECTION_RESAMPLE = 100


def make_directional_ant(max_episode_steps=1000):
    import ogbench.online_locomotion  # noqa: F401  (registers online-ant-v0)
    from ogbench.online_locomotion.wrappers import GymXYWrapper

    env = gymnasium.make('online-ant-v0', max_episode_steps=max_episode_steps)
    return GymXYWrapper(env, resample_interval=ANT_DIRECTION_RESAMPLE)


def unit(v):
    v = np.asarray(v, np.float64)
    return v / (np.linalg.norm(v, axis=-1, keepdims=True) + 1e-6)


def maze_expert_input(maze_ob, direction):
    """The AntMaze observation without its xy (first two dims), plus the unit direction to the subgoal."""
    maze_ob = np.asarray(maze_ob, np.float32)
    return np.concatenate([maze_ob[..., 2:], np.asarray(direction, np.float32)], axis=-1)


def maze_policy(sac, actor):
    """(AntMaze obs [E, 29], unit directions to the subgoals [E, 2]) -> the expert's deterministic actions [E, 8]."""
    from mcplanner.expert.sac import policy

    key = jax.random.PRNGKey(0)  # unused by the deterministic policy

    def act(obs, direction):
        return np.asarray(policy(sac, actor, maze_expert_input(obs, direction), key, deterministic=True))

    return act
