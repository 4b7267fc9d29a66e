"""Shared fixtures: tiny generated datasets and one tiny trained run, made once per test session."""

import os

import pytest

os.environ.setdefault('XLA_FLAGS', '--xla_cpu_multi_thread_eigen=false')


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


@pytest.fixture(autouse=True, scope='module')
def _free_compiled_programs():
    """Drop JAX's compiled programs after each test module. The whole suite compiles hundreds of jitted updates
    and planners; kept alive together they made XLA's CPU compiler abort late in a full run, while
    every module passed on its own."""
    yield
    import jax

    jax.clear_caches()
