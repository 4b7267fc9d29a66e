"""bench/episode_speed.py's path statistics, exactly, on paths whose answers are known."""

import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', 'bench'))
from episode_speed import path_stats  # noqa: E402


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
