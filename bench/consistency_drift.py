"""Where along the FM ODE the one-step map leaves it: G(x_t, t, 0) from points x_t on the ODE's own path.

    python bench/consistency_drift.py --checkpoint runs/pointmaze-medium-navigate-v0/cpu-seed0 [--out FILE]

For validation queries (start, goal, stride) it integrates the EMA denoiser's FM ODE from x1 = prior + eps to 0
(Heun, `--ode-steps` on the training's Karras grid), keeping every x_{t_k} on the way. A consistent model maps each
of them to the same endpoint: G(x_{t_k}, t_k, 0) = ODE(x1). Per t_k it reports the mean action norm of
G(x_{t_k}, t_k, 0) (raw units) beside that of the denoiser's E[x0 | x_{t_k}], and G's RMS distance to the ODE's
endpoint (normalized units). Bootstrapped consistency training hands each grid point's target to the next one up:
an error that compounds hop by hop shows as a distance that grows steadily with t, one made at t = 1 alone as a
step at the end.
"""

import sys

import jax.numpy as jnp
import numpy as np

from mcplanner import hardware
from mcplanner.gctm.ode import heun_step
from mcplanner.gctm.time_grid import fm_time_grid
from mcplanner.storage import write_json
from mcplanner.training.components import load_trained

sys.path.insert(0, __file__.rsplit('/', 1)[0])
from common import run_parser, validation_queries, validation_windows  # noqa: E402


def ode_path(tm, x1, cond, grid):
    """[len(grid), Q, H, D]: x at each time of the decreasing `grid` (grid[0] = 1: x1 itself)."""
    q = x1.shape[0]
    path, x = [x1], x1
    for t, u in zip(grid[:-1], grid[1:], strict=True):
        x = heun_step(tm.gctm.denoiser(tm.params, cond), x, jnp.full(q, t), jnp.full(q, u))
        path.append(x)
    return jnp.stack(path)


def drift_rows(tm, x1, cond, grid):
    """One row per grid time: G(x_t, t, 0)'s mean action norm and RMS distance to the ODE's endpoint, and the
    action norm of the denoiser's estimate g(x_t, t, t) = E[x0 | x_t] (what the FM term trains)."""
    q, od = x1.shape[0], tm.obs_dim
    path = ode_path(tm, x1, cond, grid)
    end = path[-1]
    act_norm = (
        lambda x: float(  # noqa: E731
            np.linalg.norm(tm.normalizer.denorm_act(np.asarray(x[..., od:])), axis=-1).mean()
        )
    )
    rows = []
    for t, x_t in zip(grid, path, strict=True):
        jump = tm.gctm.G(tm.params, x_t, jnp.full(q, t), jnp.zeros(q), cond) if t > 0 else x_t
        rms = float(jnp.sqrt(jnp.mean((jump - end) ** 2)))
        rms_act = float(jnp.sqrt(jnp.mean((jump[..., od:] - end[..., od:]) ** 2)))
        mean = tm.gctm.g(tm.params, x_t, jnp.full(q, t), jnp.full(q, t), cond) if t > 0 else x_t
        rows.append(
            {
                't': float(t),
                'jump_action_norm': act_norm(jump),
                'denoiser_action_norm': act_norm(mean),
                'rms_to_ode': rms,
                'rms_actions': rms_act,
            }
        )
    return rows, act_norm(end)


def main():
    p = run_parser(__doc__)
    p.add_argument('--queries', type=int, default=128)
    p.add_argument('--ode-steps', type=int, default=16)
    p.add_argument('--strides', default='1,16', help='comma-separated strides to probe (default: 1,16)')
    p.add_argument('--dataset-dir', default=None, help='default: the folder the run trained from')
    args = p.parse_args()
    tm = load_trained(args.checkpoint)
    q, tc = args.queries, tm.config.train
    ws = validation_windows(tm, args.dataset_dir)
    grid = [float(t) for t in fm_time_grid(args.ode_steps, tc.sigma_min, tc.sigma_max, tc.rho)[::-1]]
    out = {'checkpoint': args.checkpoint, 'step': tm.step, 'dataset': tm.dataset, 'queries_per_stride': q}
    out['by_stride'] = {}
    for stride in (int(k) for k in args.strides.split(',')):
        _, x1, cond = validation_queries(tm, ws, stride, q)
        rows, ode_norm = drift_rows(tm, x1, cond, grid)
        out['by_stride'][str(stride)] = {'ode_endpoint_action_norm': ode_norm, 'rows': rows}
        print(f'stride {stride}: ODE endpoint |a| {ode_norm:.3f}')
        for r in rows:
            print(
                f'  t {r["t"]:.4f}  |a| of G(x_t, t, 0) {r["jump_action_norm"]:.3f}'
                f'  of g(x_t, t, t) {r["denoiser_action_norm"]:.3f}'
                f'  RMS to ODE {r["rms_to_ode"]:.4f} (actions {r["rms_actions"]:.4f})'
            )
    out.update(hardware.provenance())
    if args.out:
        write_json(args.out, out)


if __name__ == '__main__':
    main()
