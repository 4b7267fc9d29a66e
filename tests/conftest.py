"""Shared fixtures: tiny generated datasets and one tiny trained run, made once per test session."""

import atexit
import os
import shutil
import tempfile

import pytest

# LLVM at -O0: the tests' programs compile ~2x faster and run on tiny shapes, where their speed does not matter
os.environ.setdefault('XLA_FLAGS', '--xla_cpu_multi_thread_eigen=false --xla_backend_optimization_level=0')
# One compilation cache for the session's tests, its pytest-xdist workers and the processes they start: a
# program compiled by one test (the tiny update, the planner) is loaded, not compiled again, by the next. Fresh
# per session; the process that made it (pytest itself, not a worker, which inherits it) removes it after.
if not os.environ.get('PYTEST_XDIST_WORKER'):
    os.environ['MCPLANNER_COMPILE_CACHE'] = tempfile.mkdtemp(prefix='mcplanner-test-jax-cache-')
    atexit.register(shutil.rmtree, os.environ['MCPLANNER_COMPILE_CACHE'], ignore_errors=True)

from mcplanner import compile_cache  # noqa: E402

compile_cache.enable()


@pytest.fixture(scope='session')
def data_dir(tmp_path_factory):
    from mcplanner.data.make import make_dataset

    d = tmp_path_factory.mktemp('ogbench_data')
    make_dataset('pointmaze-medium-navigate-v0', str(d), episodes=4, seed=0, show_progress=False)
    make_dataset('pointmaze-medium-stitch-v0', str(d), episodes=10, seed=0, show_progress=False)
    return str(d)


@pytest.fixture(scope='session')
def tiny_config():
    from mcplanner import configs

    return configs.load('tiny')


@pytest.fixture(scope='session')
def tiny_run(tmp_path_factory, data_dir, tiny_config):
    """A 20-step tiny training run on the navigate data (checkpoints at 10 and 20)."""
    from mcplanner.training.loop import train

    workdir = str(tmp_path_factory.mktemp('run'))
    train(tiny_config, 'pointmaze-medium-navigate-v0', workdir, data_dir, show_progress=False)
    return workdir


@pytest.fixture(scope='session')
def untrained_ant_expert(tmp_path_factory):
    """An ant expert after a handful of steps: enough to exercise the data path, not to walk."""
    from mcplanner.expert.sac import SACConfig
    from mcplanner.expert.train import ExpertConfig, train_expert

    workdir = str(tmp_path_factory.mktemp('ant_expert'))
    sac = SACConfig(hidden=(32, 32), batch_size=64, lr=1e-3)
    config = ExpertConfig(steps=32, start_steps=16, update_every=16, checkpoint_every=32, sac=sac)
    train_expert(workdir, config, show_progress=False)
    return workdir


@pytest.fixture(scope='session')
def ant_run(tmp_path_factory, untrained_ant_expert, tiny_config):
    """(dataset folder, run folder) of a tiny AntMaze dataset (2 episodes of that expert) and a tiny run on it."""
    from mcplanner.data.make import make_dataset
    from mcplanner.training.loop import train

    data = str(tmp_path_factory.mktemp('ant_data'))
    kw = dict(episodes=2, seed=0, show_progress=False, expert_dir=untrained_ant_expert)
    make_dataset('antmaze-medium-navigate-v0', data, **kw)
    workdir = str(tmp_path_factory.mktemp('ant_run'))
    train(tiny_config, 'antmaze-medium-navigate-v0', workdir, data, show_progress=False)
    return data, workdir


@pytest.fixture(autouse=True, scope='module')
def _free_compiled_programs():
    """Drop JAX's compiled programs after each test module. The whole suite compiles hundreds of jitted updates
    and planners; kept alive together they made XLA's CPU compiler abort late in a full run, while
    every module passed on its own."""
    yield
    import jax

    jax.clear_caches()
