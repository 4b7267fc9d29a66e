"""Shared helpers for the benchmarks: synthetic batches, timing, peak matmul throughput, JSON output."""

import time

import jax
import jax.numpy as jnp
import numpy as np

from mcplanner.configs import PlannerConfig

REPLAN = PlannerConfig.replan_every  # the planner's default steps between decisions: one decision's executed actions


def synthetic_batches(rng, batch_size, horizon, obs_dim, act_dim, strides=(1,)):
    """Update cost does not depend on the values, only on shapes: random normalized windows."""
    states = rng.standard_normal((batch_size, horizon, obs_dim)).astype(np.float32)
    batch = {
        'states': states,
        'actions': rng.uniform(-1, 1, (batch_size, horizon, act_dim)).astype(np.float32),
        'start': states[:, 0],
        'goal': states[:, -1],
        'stride': rng.choice(np.asarray(strides, np.int32), batch_size),
    }
    goal_batch = {
        'obs': rng.standard_normal((batch_size, obs_dim)).astype(np.float32),
        'next_obs': rng.standard_normal((batch_size, obs_dim)).astype(np.float32),
        'goal': rng.standard_normal((batch_size, obs_dim)).astype(np.float32),
        'reward': -np.ones(batch_size, np.float32),
        'mask': np.ones(batch_size, np.float32),
        'offset': np.full(batch_size, 5, np.int32),
    }
    return batch, goal_batch


def time_calls(fns, repeats, rounds=5):
    """Interleaves the callables round-robin (fair on a noisy shared machine); median seconds per call each."""
    for fn in fns.values():
        jax.block_until_ready(fn())  # compile and warm up
    samples = {k: [] for k in fns}
    for _ in range(rounds):
        for name, fn in fns.items():
            t = time.perf_counter()
            for _ in range(repeats):
                out = fn()
            jax.block_until_ready(out)
            samples[name].append((time.perf_counter() - t) / repeats)
    return {k: float(np.median(v)) for k, v in samples.items()}


def flops_of(jitted, *args, **kwargs):
    """XLA's cost-analysis FLOP count of one call (None when the backend does not report it)."""
    cost = jitted.lower(*args, **kwargs).compile().cost_analysis()
    if isinstance(cost, list):
        cost = cost[0] if cost else {}
    return float(cost.get('flops', 0.0)) or None


def matmul_peak_flops(n=1024, repeats=20):
    """Measured float32 matmul throughput of this machine (FLOP/s), the 'peak' that fractions refer to."""
    a = jnp.ones((n, n), jnp.float32)
    f = jax.jit(lambda x: x @ x)
    jax.block_until_ready(f(a))
    best = 0.0
    for _ in range(5):
        t = time.perf_counter()
        for _ in range(repeats):
            out = f(a)
        jax.block_until_ready(out)
        best = max(best, 2 * n**3 * repeats / (time.perf_counter() - t))
    return best


def seed_summary(results):
    """Per-task and overall success (mean +- std over the training seeds' evaluations, `protocol.evaluate`
    results), the per-seed overall, the mean episode length and each evaluation's minutes."""
    from mcplanner.evaluation.protocol import percent

    overall = [r['overall_success'] for r in results]
    tasks = results[0]['per_task_success']
    return {
        'per_task_success': {k: percent(np.mean([r['per_task_success'][k] for r in results])) for k in tasks},
        'overall_success_mean': percent(np.mean(overall)),
        'overall_success_std': percent(np.std(overall)),
        'per_seed': overall,
        'mean_length': float(np.mean([r['mean_length'] for r in results])),
        'eval_minutes': [round(r['eval_minutes'], 2) for r in results],
    }


def planned_episodes(trained, overrides, envs, resets, seed, max_steps):
    """A trained run's own planner and routing, with --set overrides ['planner.KEY=V', 'routing.KEY=V', ...], in
    closed loop on `envs` -> EpisodeLog."""
    from mcplanner import configs
    from mcplanner.evaluation.protocol import run_planned_episodes
    from mcplanner.planners.planner import make_planner
    from mcplanner.training.components import load_coarse_run

    config = configs.planning_of(trained.config, configs.parse_overrides(overrides))
    planner = make_planner(trained, config, load_coarse_run(config))
    return run_planned_episodes(planner, trained, envs, resets, seed, max_steps, False)


def validation_windows(trained, dataset_dir=None):
    """The run's validation split as windows at its strides, in its normalization (default: the folder it
    trained from)."""
    from mcplanner.data import files
    from mcplanner.data.sampler import WindowSampler

    _, val = files.load_pair(trained.dataset, dataset_dir or trained.dataset_dir)
    mc = trained.config.model
    return WindowSampler(
        val['observations'], val['actions'], val['terminals'], mc.horizon, mc.strides, trained.normalizer
    )


def validation_queries(trained, windows, stride, q):
    """q in-distribution queries at `stride`, the same for every run of a dataset (window draw seeded by the
    stride, latent by PRNGKey(0)): (windows batch, prior x1 [q, H, D], condition)."""
    from mcplanner.gctm.model import condition
    from mcplanner.gctm.prior import linear_prior

    rng = np.random.default_rng(stride)
    b = windows.windows(rng.choice(windows._valid_starts[windows.strides.index(stride)], q), np.full(q, stride))
    s, g = jnp.asarray(b.start), jnp.asarray(b.goal)
    h, d = trained.config.model.horizon, trained.obs_dim + trained.act_dim
    noise = jax.random.normal(jax.random.PRNGKey(0), (q, h, d))
    x1 = linear_prior(s, g, h, trained.act_dim) + trained.config.model.prior_sigma * noise
    return b, x1, condition(s, g, jnp.full(q, stride))


def validation_plans(trained, dataset_dir, q, strides=None):
    """What plan_validity and object_validity compare, on the q queries of validation_queries at each stride
    (`strides`: those of the run's to plan, default all):
    yields (stride, windows batch, source, states [q, H, obs], actions [q, H, act]) in raw units for the data,
    the straight-line prior, the one-step map G(x1, 1, 0), the two-step chain G(G(x1, 1, 0.2), 0.2, 0) and 20
    Euler steps of the FM denoiser."""
    from mcplanner.methods.flow_matching import euler_sample

    norm, windows, one = trained.normalizer, validation_windows(trained, dataset_dir), jnp.ones(q)
    for stride in windows.strides if strides is None else [k for k in windows.strides if k in strides]:
        b, x1, c = validation_queries(trained, windows, stride, q)
        G = lambda x, t, u, c=c: trained.gctm.G(trained.params, x, t * one, u * one, c)  # noqa: E731
        plans = {
            'data': np.concatenate([b.states, b.actions], -1),
            'prior': x1,
            'G(x1,1,0)': G(x1, 1.0, 0.0),
            'two-step chain': G(G(x1, 1.0, 0.2), 0.2, 0.0),
            'FM Euler 20': euler_sample(trained.gctm.denoiser(trained.params, c), x1, 20),
        }
        for name, v in plans.items():
            states, actions = np.split(np.asarray(v), [trained.obs_dim], axis=-1)
            yield stride, b, name, norm.denorm_obs(states), norm.denorm_act(actions)


def run_parser(doc, overrides=False, many=False, checkpoint_required=True):
    """The arguments every bench on trained runs shares: --checkpoint RUN (several with `many`: one per training
    seed), --out JSON (and --set overrides)."""
    import argparse

    p = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--checkpoint', required=checkpoint_required, metavar='RUN', nargs='+' if many else None)
    p.add_argument('--out', default=None, help='JSON path')
    if overrides:
        p.add_argument('--set', action='append', default=[], metavar='SECTION.KEY=VALUE', help='planner.*, routing.*')
    return p


def validation_parser(doc, queries=128):
    """run_parser's arguments and the validation benches' own: --step (a kept checkpoint; default the last),
    --queries per stride, --dataset-dir."""
    p = run_parser(doc)
    p.add_argument('--step', type=int, default=None, help='the checkpoint step to load (default: the last)')
    p.add_argument('--queries', type=int, default=queries)
    p.add_argument('--dataset-dir', default=None, help='default: the folder the run trained from')
    return p


def fresh_planner(name, method='mcplanner', obs_dim=2, act_dim=2):
    """A Planner of freshly initialized networks for `method` under the named config, with that method's planner
    choices and no routing: latency is shape-bound, so no checkpoint is needed."""
    from mcplanner import configs
    from mcplanner.gctm.model import make_gctm, uniform_stats
    from mcplanner.methods import inverse_dynamics
    from mcplanner.planners.planner import Planner, PlannerModel
    from mcplanner.planners.routing import Routing
    from mcplanner.training import critic_update
    from mcplanner.training.components import init_state

    config = configs.load(name, method=method)
    d = obs_dim + act_dim
    gctm = make_gctm(config.model, obs_dim, d, uniform_stats(config.model.strides, d))
    state, _ = init_state(config, gctm, obs_dim, act_dim)
    critic = critic_update.create(jax.random.PRNGKey(1), obs_dim, config.critic)
    inverse = None
    if configs.executes_inverse(config):
        inverse = inverse_dynamics.create(jax.random.PRNGKey(2), obs_dim, act_dim, config.inverse)
    pm = PlannerModel(
        gctm,
        critic.net,
        obs_dim,
        act_dim,
        config.model.horizon,
        config.critic.discount,
        method=str(config.train.method),
        inverse_net=None if inverse is None else inverse.net,
    )
    return Planner(
        params=state.ema_params,
        critic_params=critic.params,
        routing=Routing(),
        model=pm,
        config=config.planner,
        routing_config=configs.RoutingConfig(),
        strides=tuple(config.model.strides),
        sigma=float(config.model.prior_sigma),
        inverse_params=None if inverse is None else inverse.params,
    )
