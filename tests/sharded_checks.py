"""Run by tests/test_sharding.py in a process with two forced CPU devices
(XLA_FLAGS=--xla_force_host_platform_device_count=2): the sharded paths give one device's results.

    python tests/sharded_checks.py DATA_DIR WORK_DIR ONE_DEVICE_RUN

ONE_DEVICE_RUN is the `tiny` config's 20-step run on one device (the tests' `tiny_run`, checkpoints at 10
and 20): the reference that every layout must reproduce.
"""

import os
import shutil
import sys

import jax
import numpy as np

from mcplanner import compile_cache, configs, sharding
from mcplanner.planners.decision import decide
from mcplanner.planners.planner import make_planner
from mcplanner.training import loop
from mcplanner.training.components import load_trained
from mcplanner.training.logger import read_csv

DATASET = 'pointmaze-medium-navigate-v0'


def close(a, b, what):
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b), strict=True):
        np.testing.assert_allclose(np.asarray(x), np.asarray(y), rtol=2e-4, atol=2e-5, err_msg=what)


def check_resume_across_layouts(config, data_dir, work, one):
    """2 devices for 10 steps: the reference's logged losses, and its checkpoint, restored on one device, is the
    reference's step 10. The reference's step-10 checkpoint resumed on 2 devices to step 20: the reference's
    EMA params at 20. (Both directions without compiling a second one-device update.)"""
    two, one_two = (os.path.join(work, name) for name in ('two', 'one_two'))
    split = loop.train(config, DATASET, two, data_dir, show_progress=False, stop_after=10, devices=2)
    assert split['devices'] == 2, split
    close(load_trained(one, step=10).params, load_trained(two).params, '2-device checkpoint restored on one device')
    shutil.copytree(one, one_two)
    shutil.rmtree(os.path.join(one_two, 'checkpoints', '20'))
    loop.train(config, DATASET, one_two, data_dir, resume=True, show_progress=False, devices=2)
    reference = load_trained(one)
    close(reference.params, load_trained(one_two).params, 'one device to step 10, then 2 devices to 20')
    losses = [[float(r['train/loss']) for r in read_csv(os.path.join(w, 'metrics.csv'))] for w in (one, two)]
    np.testing.assert_allclose(losses[0][:2], losses[1], rtol=2e-4, err_msg='logged losses, 2 devices vs 1')
    return reference


def check_decide(trained, mesh):
    planner = make_planner(trained)
    rng = np.random.default_rng(0)
    obs, goal = (rng.normal(size=(4, trained.obs_dim)).astype(np.float32) for _ in range(2))
    key = jax.random.PRNGKey(3)
    one = decide(planner, obs, goal, key)
    two = decide(sharding.replicate(planner, mesh), *sharding.split((obs, goal), mesh), key)
    close(one.dense.actions, two.dense.actions, 'dense actions of a decision split over 2 devices')
    close(one.subgoal, two.subgoal, 'subgoals of a decision split over 2 devices')


def main(data_dir, work, one_device_run):
    compile_cache.enable()
    assert jax.device_count() == 2, f'expected 2 forced host devices, got {jax.device_count()}'
    config = configs.load('tiny')
    mesh = sharding.make_mesh(0)
    assert mesh.size == 2
    trained = check_resume_across_layouts(config, data_dir, work, one_device_run)
    check_decide(trained, mesh)
    print('sharded checks passed')


if __name__ == '__main__':
    main(*sys.argv[1:4])
