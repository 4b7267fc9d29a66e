"""How well the plan's first actions predict the data's, given the same state: is the GCTM a policy?

    python bench/first_action.py --checkpoint runs/antmaze-medium-navigate-v0/cpu-seed0 [--out FILE]

A decision executes the first planner.replan_every actions of the dense plan open loop. Where those are the
expert's actions for the observed state, the plan walks the agent as the data's expert does. Queries are
stride-1 windows of the validation split (start = the window's first state, goal = its last, as the dense level
is queried). Each source's actions are compared with the data's actions of the same window, in raw units, per
action dimension, at step 0 and over the first REPLAN steps:

    data mean       the validation actions' mean (what a model that ignores the state could do best)
    G(x1,1,0)       the one-step map the planner executes (planner.endpoint 'jump')
    two-step chain  G(G(x1, 1, 0.2), 0.2, 0)
    FM Euler 20     20 Euler steps of the same network's flow-matching denoiser
    inverse model   f(s_t, the data's state track_ahead steps on), the run's inverse model (where it has one),
                    fed the data's states: an upper bound for tracking a perfect plan

`explained` is 1 - MSE / the data mean's MSE (0: no better than ignoring the state, 1: the data's own). The
data's expert adds noise of its own (OGBench: Gaussian, std 0.2 on the ant's torques), so no source can explain
the variance that noise adds.
"""

import sys

import jax.numpy as jnp
import numpy as np

from mcplanner import hardware
from mcplanner.storage import write_json
from mcplanner.training.components import load_trained

sys.path.insert(0, __file__.rsplit('/', 1)[0])
from common import REPLAN, validation_parser, validation_plans  # noqa: E402


def errors(actions, data):
    """Per-dimension MSE of actions [q, H, act] against the data's, at step 0 and over the first REPLAN steps."""
    return {
        'mse_step0': float(((actions[:, 0] - data[:, 0]) ** 2).mean()),
        f'mse_first_{REPLAN}': float(((actions[:, :REPLAN] - data[:, :REPLAN]) ** 2).mean()),
    }


def inverse_actions(tm, states, ahead):
    """[q, REPLAN, act] raw: the run's inverse model toward the data's state `ahead` steps on, from each of the
    first REPLAN states of windows [q, H, obs] (raw)."""
    norm, q, h = tm.normalizer, states.shape[0], states.shape[1]
    steps = np.arange(REPLAN)
    target_at = np.minimum(steps + ahead, h - 1)
    obs = norm.norm_obs(jnp.asarray(states[:, steps].reshape(q * REPLAN, -1)))
    target = norm.norm_obs(jnp.asarray(states[:, target_at].reshape(q * REPLAN, -1)))
    gap = jnp.asarray(np.tile(target_at - steps, q), jnp.int32)
    out = tm.inverse_net.apply(tm.inverse_params, obs, target, gap)
    return np.asarray(norm.denorm_act(out)).reshape(q, REPLAN, -1)


def scored(sources, data):
    """{source: errors} for actions [q, H, act] against the data's, each with `explained`: 1 - MSE / the MSE of
    the data's mean action (0: no better than ignoring the state; 1: the data's own actions)."""
    mean = np.broadcast_to(data.reshape(-1, data.shape[-1]).mean(0), data.shape)
    base = errors(mean, data)
    rows = {'data mean': base, **{name: errors(a, data) for name, a in sources.items()}}
    for r in rows.values():
        for key in list(r):
            r[key.replace('mse', 'explained')] = 1 - r[key] / base[key]
    return rows


def compare(tm, dataset_dir, q, ahead):
    """{source: errors} of the plans' actions at stride 1 and (with one) the run's inverse model's, aimed `ahead`
    steps on."""
    plans = {name: (states, acts) for _, _, name, states, acts in validation_plans(tm, dataset_dir, q, strides=[1])}
    if not plans:
        raise SystemExit(f'{tm.workdir} was not trained at stride 1: the dense level it plans has no windows here')
    data_states, data = (np.asarray(a) for a in plans.pop('data'))
    plans.pop('prior')  # zero actions: a row no better than the data mean's
    sources = {name: np.asarray(acts) for name, (_, acts) in plans.items()}
    if tm.inverse_net is not None:
        sources[f'inverse model, {ahead} ahead'] = inverse_actions(tm, data_states, ahead)
    return scored(sources, data)


def main():
    p = validation_parser(__doc__, queries=512)
    p.add_argument('--track-ahead', type=int, default=None, help="the inverse model's gap (default: the run's)")
    args = p.parse_args()
    tm = load_trained(args.checkpoint, args.step)
    ahead = args.track_ahead or int(tm.config.planner.track_ahead)
    rows = compare(tm, args.dataset_dir, args.queries, ahead)
    var0 = rows['data mean']['mse_step0']
    print(f"{tm.dataset}, step {tm.step}: the data mean action's MSE per dimension {var0:.3f} (raw units)")
    for name, r in rows.items():
        print(
            f'  {name:26s} MSE step 0 {r["mse_step0"]:.3f} (explained {r["explained_step0"]:+.2f})'
            f'  first {REPLAN} {r[f"mse_first_{REPLAN}"]:.3f} (explained {r[f"explained_first_{REPLAN}"]:+.2f})'
        )
    if args.out:
        out = {
            'checkpoint': args.checkpoint,
            'step': tm.step,
            'dataset': tm.dataset,
            'queries': args.queries,
            'track_ahead': ahead if tm.inverse_net is not None else None,
            'sources': rows,
            **hardware.provenance(),
        }
        write_json(args.out, out)


if __name__ == '__main__':
    main()
