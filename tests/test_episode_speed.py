"""bench/episode_speed.py's path statistics, exactly, on paths whose answers are known."""

import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', 'bench'))
import episode_speed  # noqa: E402
from episode_speed import data_motion, path_stats  # noqa: E402


def test_straight_zigzag_and_stalled_paths():
    straight = np.zeros((17, 2))
    straight[:, 0] = 0.1 * np.arange(17)
    np.testing.assert_allclose(path_stats(straight), (0.1, 0.0, 1.0))
    zigzag = straight.copy()
    zigzag[1::2, 1] = 0.1  # every step 0.1 sideways as well: 0.141 per step for 0.1 of ground
    np.testing.assert_allclose(path_stats(zigzag), (np.sqrt(0.02), 0.0, 1 / np.sqrt(2)))
    stalled = straight.copy()
    stalled[9:] = stalled[8]  # stops after the first block
    speed, slow, net = path_stats(stalled)
    np.testing.assert_allclose((speed, slow, net), (0.05, 0.5, 1.0))


def test_the_datas_motion_is_measured_within_its_episodes(monkeypatch):
    # Two 17-step episodes, a straight one and a zig-zag one; the jump from the first's end back to the second's
    # start is no step of either.
    straight = np.zeros((17, 2))
    straight[:, 0] = 0.1 * np.arange(17)
    zigzag = straight.copy()
    zigzag[1::2, 1] = 0.1
    terminals = np.zeros(34, np.int32)
    terminals[[16, 33]] = 1
    train = {'observations': np.concatenate([straight, zigzag]), 'terminals': terminals}
    monkeypatch.setattr(episode_speed.files, 'load_pair', lambda dataset, dataset_dir: (train, None))
    speed, net = data_motion('any')
    np.testing.assert_allclose(speed, (0.1 + np.sqrt(0.02)) / 2)
    np.testing.assert_allclose(net, 3.2 / (1.6 + 16 * np.sqrt(0.02)))
