"""Collect OGBench datasets with the `ogbench` package's environments and oracles, following OGBench's protocol.

Episodes are written into preallocated arrays (sizes are known up front), in OGBench's own keys and dtypes:
`observations`, `actions`, `qpos`, `qvel` float32, `terminals` bool (1 on each episode's last step), and
`button_states` int64 where the env has buttons.
"""

import gymnasium
import numpy as np

from mcplanner.data.maze_geometry import MazeGeometry
from mcplanner.data.registry import MAZE_FAMILIES


def _make_env(spec):
    if spec.family in MAZE_FAMILIES:
        import ogbench.locomaze  # noqa: F401  (registers the envs)

        return gymnasium.make(spec.env_name, terminate_at_goal=False, max_episode_steps=spec.episode_steps)
    import ogbench.manipspace  # noqa: F401

    return gymnasium.make(
        spec.env_name, terminate_at_goal=False, mode='data_collection', max_episode_steps=spec.episode_steps
    )


class _Buffer:
    """Preallocated per-key arrays for `episodes` x `steps` transitions."""

    def __init__(self, episodes, steps):
        self.size = episodes * steps
        self.arrays = {}
        self.pos = 0

    def add(self, **values):
        for key, value in values.items():
            value = np.asarray(value)
            if key not in self.arrays:
                dtype = bool if key == 'terminals' else (np.int64 if key == 'button_states' else np.float32)
                self.arrays[key] = np.zeros((self.size,) + value.shape, dtype=dtype)
            self.arrays[key][self.pos] = value
        self.pos += 1


def point_oracle_action(ob, direction):
    """OGBench's point 'expert': the unit direction to the oracle subgoal."""
    return direction


def _maze_episodes(spec, env, geometry, rng, total_episodes, expert_action):
    """Yields each episode as a list of per-step rows. `expert_action(ob, unit direction to the oracle subgoal)`
    is the noise-free action; Gaussian noise of std `spec.noise` is added and the result clipped to [-1, 1]."""
    u = env.unwrapped
    all_cells = geometry.free_cells
    vertex_cells = geometry.vertex_cells()
    for _ in range(total_episodes):
        init_ij = all_cells[rng.integers(len(all_cells))]
        if spec.kind == 'navigate':
            goal_ij = vertex_cells[rng.integers(len(vertex_cells))]
        else:  # stitch: a goal exactly 4 cells away by BFS
            near = geometry.cells_at_distance(init_ij, 4)
            goal_ij = near[rng.integers(len(near))] if near else init_ij
        ob, _ = env.reset(options=dict(task_info=dict(init_ij=init_ij, goal_ij=goal_ij)))
        rows = []
        done = False
        while not done:
            direction = geometry.oracle_direction(u.get_xy(), u.cur_goal_xy)
            clean = np.asarray(expert_action(ob, direction), np.float64)
            action = np.clip(clean + rng.normal(0.0, spec.noise, clean.shape), -1.0, 1.0)
            next_ob, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
            if info['success'] and spec.kind == 'navigate':
                u.set_goal(vertex_cells[rng.integers(len(vertex_cells))])
            rows.append(
                dict(observations=ob, actions=action, terminals=done, qpos=info['prev_qpos'], qvel=info['prev_qvel'])
            )
            ob = next_ob
        yield rows


def _p_stack(env_name, rng):
    if 'single' in env_name:
        return 0.0
    if 'double' in env_name:
        return rng.uniform(0.0, 0.25)
    if 'triple' in env_name:
        return rng.uniform(0.05, 0.35)
    if 'quadruple' in env_name:
        return rng.uniform(0.1, 0.5)
    return 0.5


def _scene_healthy(qpos):
    """OGBench's check: the cube stays visible unless it is in the drawer."""
    block = np.asarray(qpos)[:, 14:17]
    too_right = (block[:, 1] >= 0.29).any()
    too_left = ((block[:, 1] <= -0.3) & ((block[:, 2] < 0.06) | (block[:, 2] > 0.08))).any()
    return not (too_right or too_left)


def _manip_oracles(spec, env):
    from ogbench.manipspace.oracles.plan.button_plan import ButtonPlanOracle
    from ogbench.manipspace.oracles.plan.cube_plan import CubePlanOracle
    from ogbench.manipspace.oracles.plan.drawer_plan import DrawerPlanOracle
    from ogbench.manipspace.oracles.plan.window_plan import WindowPlanOracle

    kw = dict(env=env, noise=spec.noise, noise_smoothing=0.5)
    if spec.env_name.startswith('cube'):
        return {'cube': CubePlanOracle(**kw)}
    if spec.env_name.startswith('scene'):
        return {
            'cube': CubePlanOracle(**kw),
            'button': ButtonPlanOracle(**kw),
            'drawer': DrawerPlanOracle(**kw),
            'window': WindowPlanOracle(**kw),
        }
    return {'button': ButtonPlanOracle(**kw, gripper_always_closed=True)}


def _manip_episodes(spec, env, rng, total_episodes):
    oracles = _manip_oracles(spec, env)
    has_buttons = hasattr(env.unwrapped, '_cur_button_states')
    for _ in range(total_episodes):
        while True:  # scene episodes that fail the health check are redone
            ob, info = env.reset()
            p_stack = _p_stack(spec.env_name, rng)
            agent = oracles[info['privileged/target_task']]
            agent.reset(ob, info)
            rows = []
            done = False
            while not done:
                action = np.clip(np.asarray(agent.select_action(ob, info)), -1.0, 1.0)
                next_ob, _, terminated, truncated, info = env.step(action)
                done = terminated or truncated
                if agent.done:
                    agent_ob, agent_info = env.unwrapped.set_new_target(p_stack=p_stack)
                    agent = oracles[agent_info['privileged/target_task']]
                    agent.reset(agent_ob, agent_info)
                row = dict(
                    observations=ob, actions=action, terminals=done, qpos=info['prev_qpos'], qvel=info['prev_qvel']
                )
                if has_buttons:
                    row['button_states'] = info['prev_button_states']
                rows.append(row)
                ob = next_ob
            if spec.env_name.startswith('scene') and not _scene_healthy([r['qpos'] for r in rows]):
                continue
            break
        yield rows


def chunk_seeds(seed, index):
    """(numpy global seed, default_rng, env seed) of chunk `index`: each chunk draws from its own streams, so chunks
    can be collected in any order, by any process, and a resumed run redraws exactly the chunks it lacks."""
    sequence = np.random.SeedSequence([seed, index])
    global_seed, env_seed = (int(v) for v in sequence.generate_state(2))
    return global_seed, np.random.default_rng(sequence), env_seed


def collect_chunk(spec, seed, index, count, expert_action=None, progress=None):
    """Episodes of chunk `index` (`count` of them) as a dict of arrays, OGBench's keys and dtypes.

    AntMaze needs `expert_action(ob, direction)`, the trained ant expert (see mcplanner.expert).
    `progress(n)` is called after each episode. The OGBench oracles and env noise draw from numpy's global
    RNG, so it is seeded here too: same seed and chunk, same episodes.
    """
    global_seed, rng, env_seed = chunk_seeds(seed, index)
    np.random.seed(global_seed)
    env = _make_env(spec)
    env.reset(seed=env_seed)
    if spec.family in MAZE_FAMILIES:
        if spec.family == 'antmaze' and expert_action is None:
            raise ValueError(f'{spec.name} needs expert_action, the trained ant expert')
        act = point_oracle_action if spec.family == 'pointmaze' else expert_action
        episodes = _maze_episodes(spec, env, MazeGeometry.from_env(env), rng, count, act)
    else:
        episodes = _manip_episodes(spec, env, rng, count)
    buffer = _Buffer(count, spec.episode_steps)
    for rows in episodes:
        for row in rows:
            buffer.add(**row)
        if progress is not None:
            progress(1)
    env.close()
    return {k: v[: buffer.pos] for k, v in buffer.arrays.items()}
