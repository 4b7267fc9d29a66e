"""How well a trained run's critic knows the maze: its steps-to-goal estimate against the BFS shortest path.

    python bench/critic_quality.py --checkpoint runs/pointmaze-medium-navigate-v0/cpu-seed0 [--out FILE]

For random pairs of free cells (points drawn uniformly inside each cell), the critic's d(s, g) =
steps_to_goal(V(s, g)) is compared with the BFS distance in cells between them: the Spearman rank correlation,
and the share of (pair, pair) comparisons ordered the same way. Planning ranks subgoals and candidates by this
value, so its ranking is what matters, not its scale. The straight-line distance is reported beside it: a
critic that ranks no better than that has not learned the walls. "Greedy success" walks the cell graph from
each start cell, always to the free neighbour (or stays) whose centre the critic (or the straight line) puts
closest to the goal cell's centre, and counts the pairs that reach the goal within 2 x BFS + 2 moves: whether
the critic alone could steer around the walls. "Scale along episodes" is the critic's median d(s_t, s_{t+k}) for
states k steps apart inside one training episode (k real steps, an upper bound of the shortest path): the
waypoint graph sums such short-range estimates, so their ratio to k is the graph's unit in real steps. It is
reported over all pairs and over the pairs where the expert moved (routing/step_scale.moving: stitch episodes hover
at their goal for most of their 201 steps).
"""

import argparse

import jax.numpy as jnp
import numpy as np

from mcplanner import hardware
from mcplanner.data import files
from mcplanner.data.maze_geometry import MazeGeometry
from mcplanner.evaluation.protocol import make_eval_env
from mcplanner.networks.critic import steps_to_goal
from mcplanner.planners.routing import step_scale
from mcplanner.storage import write_json
from mcplanner.training.components import load_trained


def _ranks(x):
    order = np.argsort(x, kind='stable')
    r = np.empty(len(x))
    r[order] = np.arange(len(x))
    return r


def spearman(a, b):
    return float(np.corrcoef(_ranks(a), _ranks(b))[0, 1])


def pair_agreement(a, b, rng, n=20000):
    """Share of random index pairs (i, j) with b_i != b_j that a orders the same way as b."""
    i, j = rng.integers(0, len(a), n), rng.integers(0, len(a), n)
    keep = b[i] != b[j]
    return float(np.mean(np.sign(a[i] - a[j])[keep] == np.sign(b[i] - b[j])[keep]))


def greedy_success(geo, distance_fn, si, gi):
    """Share of (start cell, goal cell) pairs that greedy descent of distance_fn(xy_from, xy_to) [P] reaches."""
    centres = np.stack([geo.ij_to_xy(ij) for ij in geo.free_cells])
    moves = [(0, 0), (-1, 0), (1, 0), (0, -1), (0, 1)]
    nb = np.array(
        [[geo._index.get((i + di, j + dj), k) for di, dj in moves] for k, (i, j) in enumerate(geo.free_cells)]
    )
    cur = si.copy()
    budget = 2 * geo.dist[si, gi] + 2
    reached = cur == gi
    for step in range(int(budget.max())):
        cand = nb[cur]  # [P, 5]
        d = distance_fn(centres[cand].reshape(-1, 2), np.repeat(centres[gi], len(moves), axis=0)).reshape(cand.shape)
        cur = np.where(reached, cur, cand[np.arange(len(cur)), np.argmin(d, axis=1)])
        reached |= (cur == gi) & (step < budget)
    return float(reached.mean())


def scale_along_episodes(tm, offsets, seed, dataset_dir=None, pairs=4000):
    """({k: the critic's median steps between training states k steps apart in one episode}, the same over the
    pairs where the expert moved (step_scale.moving, what calibration uses)), on pairs drawn as a run's stored
    step pairs are (routing/step_scale.draw_pairs)."""
    train, _ = files.load_pair(tm.dataset, dataset_dir)
    drawn = step_scale.draw_pairs(train['observations'], train['terminals'], offsets, per_offset=pairs, seed=seed)

    def medians(a, b, k):
        v = tm.critic_net.apply(tm.critic_params, *(jnp.asarray(tm.normalizer.norm_obs(x)) for x in (a, b)))
        steps = np.asarray(steps_to_goal(v, tm.config.critic.discount))
        return {str(off): float(np.median(steps[k == off])) for off in np.unique(k)}

    return medians(*drawn), medians(*step_scale.moving(drawn))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--checkpoint', required=True)
    p.add_argument('--pairs', type=int, default=4000)
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--offsets', type=int, nargs='*', default=[2, 4, 8, 16, 31, 62, 124])
    p.add_argument('--dataset-dir', default=None, help='default: the folder the run trained from')
    p.add_argument('--out', default=None)
    args = p.parse_args()
    tm = load_trained(args.checkpoint)
    if tm.critic_net is None:
        raise SystemExit(f'{args.checkpoint} was trained without a critic (critic.enabled false)')
    env = make_eval_env(tm.dataset)
    geo = MazeGeometry.from_env(env)
    env.close()
    rng = np.random.default_rng(args.seed)
    n = len(geo.free_cells)
    si, gi = rng.integers(0, n, args.pairs), rng.integers(0, n, args.pairs)
    jitter = lambda: rng.uniform(-0.4, 0.4, (args.pairs, 2)) * geo.unit  # noqa: E731
    s_xy = np.stack([geo.ij_to_xy(geo.free_cells[k]) for k in si]) + jitter()
    g_xy = np.stack([geo.ij_to_xy(geo.free_cells[k]) for k in gi]) + jitter()
    bfs = geo.dist[si, gi].astype(np.float64)
    euclid = np.linalg.norm(s_xy - g_xy, axis=-1)

    def lift(xy):  # PointMaze observations are xy; other dims (none here) would stay at the data mean
        obs = np.tile(tm.normalizer.obs_mean, (len(xy), 1)).astype(np.float32)
        obs[:, :2] = xy
        return jnp.asarray(tm.normalizer.norm_obs(obs))

    far = bfs >= 3

    def critic_distance(a, b):
        v = tm.critic_net.apply(tm.critic_params, lift(a), lift(b))
        return np.asarray(steps_to_goal(v, tm.config.critic.discount), np.float64)

    d = critic_distance(s_xy, g_xy)
    pairs = min(args.pairs, 1000)
    along, along_moving = scale_along_episodes(tm, args.offsets, args.seed, args.dataset_dir or tm.dataset_dir)
    out = {
        'checkpoint': args.checkpoint,
        'dataset': tm.dataset,
        'step': tm.step,
        'pairs': args.pairs,
        'spearman_critic_vs_bfs': spearman(d, bfs),
        'spearman_euclid_vs_bfs': spearman(euclid, bfs),
        'pair_agreement_critic': pair_agreement(d, bfs, rng),
        'pair_agreement_euclid': pair_agreement(euclid, bfs, rng),
        'spearman_critic_vs_bfs_far_pairs': spearman(d[far], bfs[far]),
        'spearman_euclid_vs_bfs_far_pairs': spearman(euclid[far], bfs[far]),
        'critic_steps_per_bfs_cell': float(np.median(d[bfs > 0] / bfs[bfs > 0])),
        'greedy_success_critic': greedy_success(geo, critic_distance, si[:pairs], gi[:pairs]),
        'greedy_success_euclid': greedy_success(
            geo, lambda a, b: np.linalg.norm(a - b, axis=-1), si[:pairs], gi[:pairs]
        ),
        'critic_steps_at_episode_offsets': along,
        'critic_steps_at_episode_offsets_moving': along_moving,
        **hardware.provenance(),
    }
    for k, v in out.items():
        print(f'{k}: {v:.3f}' if isinstance(v, float) else f'{k}: {v}')
    if args.out:
        write_json(args.out, out)


if __name__ == '__main__':
    main()
