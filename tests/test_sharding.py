"""Data parallelism (mcplanner/sharding.py): meshes, row padding, and the sharded paths on 2 forced devices."""

import os
import subprocess
import sys

import numpy as np
import pytest

from mcplanner import sharding
from mcplanner.errors import UserError
from mcplanner.planners.closed_loop import _padded_rows


def test_a_mesh_takes_the_devices_asked_for():
    assert sharding.make_mesh(0).size == sharding.make_mesh(1).size == 1  # this process sees one CPU device
    with pytest.raises(UserError, match='--devices 3: this process sees 1'):
        sharding.make_mesh(3)


def test_one_device_splits_nothing_and_commits_the_state_to_its_device():
    mesh = sharding.make_mesh(1)
    x = {'a': np.arange(6.0).reshape(3, 2)}
    assert sharding.split(x, mesh) is x
    placed = sharding.replicate(x, mesh)['a']
    assert placed.committed and placed.devices() == {mesh.devices.flat[0]}  # as a restored checkpoint's arrays
    np.testing.assert_array_equal(placed, x['a'])


def test_a_batch_that_does_not_split_is_refused():
    class TwoDevices:
        size = 2

    with pytest.raises(UserError, match='train.batch_size 7 does not split over 2 devices'):
        sharding.check_divisible(7, TwoDevices(), 'train.batch_size')


def test_padded_rows_round_up_to_the_devices():
    live = np.array([0, 3, 4])
    np.testing.assert_array_equal(_padded_rows(live, 10), [0, 3, 4])  # 10 -> 5 -> 3 rows
    np.testing.assert_array_equal(_padded_rows(live, 10, multiple=2), [0, 3, 4, 0])
    np.testing.assert_array_equal(_padded_rows(np.arange(10), 10, multiple=4), list(range(10)) + [0, 0])


@pytest.mark.slow
def test_two_devices_give_one_devices_losses_plans_and_checkpoints(data_dir, tiny_run, tmp_path):
    """tests/sharded_checks.py in a process with 2 forced host devices: training on 2 devices logs one device's
    losses, checkpoints restore across layouts (2 -> 1 and 1 -> 2 devices) as the one-device run's, and a decision
    split over 2 devices equals the unsplit one."""
    env = {**os.environ, 'XLA_FLAGS': os.environ['XLA_FLAGS'] + ' --xla_force_host_platform_device_count=2'}
    here = os.path.dirname(__file__)
    script = os.path.join(here, 'sharded_checks.py')
    done = subprocess.run(
        [sys.executable, script, data_dir, str(tmp_path), tiny_run],
        env=env,
        capture_output=True,
        text=True,
        timeout=1200,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-6000:]
    assert 'sharded checks passed' in done.stdout
