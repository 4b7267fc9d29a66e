"""Dataset generation: OGBench layout, protocol counts, atomic writes, clear errors."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import ogbench
import pytest

from mcplanner.data import files
from mcplanner.data.make import make_dataset
from mcplanner.data.registry import DATASETS, dataset_paths, get_spec
from mcplanner.errors import UserError


def test_generated_files_load_through_ogbench(data_dir):
    env, train, val = ogbench.make_env_and_datasets('pointmaze-medium-navigate-v0', dataset_dir=data_dir)
    # 4 train episodes of 1001 steps; ogbench drops each episode's last step for next_observations.
    assert train['observations'].shape == (4 * 1000, 2)
    assert train['observations'].dtype == np.float32
    assert val['observations'].shape == (1 * 1000, 2)
    env.close()


def test_files_have_ogbench_keys_and_dtypes(data_dir):
    train_path, _ = dataset_paths('pointmaze-medium-navigate-v0', data_dir)
    with np.load(train_path) as f:
        assert set(f.files) == {'observations', 'actions', 'terminals', 'qpos', 'qvel'}
        assert f['terminals'].dtype == bool
        for k in ('observations', 'actions', 'qpos', 'qvel'):
            assert f[k].dtype == np.float32
        assert np.abs(f['actions']).max() <= 1.0


@pytest.mark.parametrize(
    'name,episodes,length', [('pointmaze-medium-navigate-v0', 4, 1001), ('pointmaze-medium-stitch-v0', 10, 201)]
)
def test_episode_counts_and_lengths_match_protocol(data_dir, name, episodes, length):
    train, val = files.load_pair(name, data_dir)
    starts, ends = files.episode_bounds(train['terminals'])
    assert len(starts) == episodes
    assert set((ends - starts + 1).tolist()) == {length}
    vs, ve = files.episode_bounds(val['terminals'])
    assert len(vs) == max(1, episodes // 10)
    assert get_spec(name).episode_steps == length


def test_every_published_figure_names_a_supported_dataset():
    from mcplanner.evaluation.reference import PUBLISHED

    assert set(PUBLISHED) <= set(DATASETS)
    assert PUBLISHED['antmaze-giant-navigate-v0'] == (48, 77, 'OTA')  # REFERENCE.md: the paper's, then OTA's
    assert sum(name.startswith('antmaze') for name in PUBLISHED) == 8


def test_published_sizes_in_registry():
    assert (
        DATASETS['pointmaze-medium-navigate-v0'].episodes,
        DATASETS['pointmaze-medium-navigate-v0'].episode_steps,
    ) == (1000, 1001)
    assert (
        DATASETS['pointmaze-giant-navigate-v0'].episodes,
        DATASETS['pointmaze-giant-navigate-v0'].episode_steps,
    ) == (500, 2001)
    for m in ('medium', 'large', 'giant', 'teleport'):
        spec = DATASETS[f'pointmaze-{m}-stitch-v0']
        assert (spec.episodes, spec.episode_steps, spec.val_episodes) == (5000, 201, 500)
    assert DATASETS['cube-triple-play-v0'].episodes == 3000
    assert DATASETS['puzzle-4x6-play-v0'].episodes == 5000


def test_stitch_goals_are_four_cells_away(data_dir):
    from mcplanner.data.maze_geometry import MazeGeometry
    from mcplanner.evaluation.protocol import make_eval_env

    env = make_eval_env('pointmaze-medium-stitch-v0')
    geo = MazeGeometry.from_env(env)
    env.close()
    train, _ = files.load_pair('pointmaze-medium-stitch-v0', data_dir)
    starts, ends = files.episode_bounds(train['terminals'])
    # The oracle walks toward a cell 4 BFS steps away: no episode ends farther than ~5 cells from its start.
    for s, e in zip(starts, ends, strict=True):
        a = geo.cell_index(tuple(v[0] for v in geo.xy_to_ij(train['observations'][s][None])))
        b = geo.cell_index(tuple(v[0] for v in geo.xy_to_ij(train['observations'][e][None])))
        assert geo.dist[a, b] <= 5


def test_same_seed_same_data(tmp_path):
    a = make_dataset('pointmaze-medium-stitch-v0', str(tmp_path / 'a'), episodes=2, seed=3, show_progress=False)
    b = make_dataset('pointmaze-medium-stitch-v0', str(tmp_path / 'b'), episodes=2, seed=3, show_progress=False)
    with np.load(a['paths'][0]) as fa, np.load(b['paths'][0]) as fb:
        np.testing.assert_array_equal(fa['observations'], fb['observations'])


def test_existing_files_are_kept_without_force(tmp_path):
    d = str(tmp_path)
    make_dataset('pointmaze-medium-stitch-v0', d, episodes=2, show_progress=False)
    path = dataset_paths('pointmaze-medium-stitch-v0', d)[0]
    before = os.path.getmtime(path)
    out = make_dataset('pointmaze-medium-stitch-v0', d, episodes=3, show_progress=False)
    assert out['status'] == 'exists' and os.path.getmtime(path) == before
    out = make_dataset('pointmaze-medium-stitch-v0', d, episodes=3, force=True, show_progress=False)
    assert out['status'] == 'generated' and out['episodes'] == 3
    meta = json.load(open(files.meta_path('pointmaze-medium-stitch-v0', d)))
    assert meta['episodes'] == 3 and 'seed' in meta


def test_unknown_name_lists_supported():
    with pytest.raises(UserError, match='pointmaze-medium-navigate-v0'):
        get_spec('pointmaze-huge-navigate-v0')
    with pytest.raises(UserError, match='antmaze-medium-navigate-v0'):
        get_spec('humanoidmaze-medium-navigate-v0')
    assert get_spec('antmaze-large-stitch-v0').family == 'antmaze'
    assert get_spec('antmaze-large-stitch-v0').noise == 0.2


def test_truncated_file_names_file_and_fix(tmp_path):
    d = str(tmp_path)
    make_dataset('pointmaze-medium-stitch-v0', d, episodes=2, show_progress=False)
    path = dataset_paths('pointmaze-medium-stitch-v0', d)[0]
    data = open(path, 'rb').read()
    open(path, 'wb').write(data[: len(data) // 2])
    with pytest.raises(UserError) as e:
        files.load_pair('pointmaze-medium-stitch-v0', d)
    assert path in str(e.value) and 'mcplanner data make pointmaze-medium-stitch-v0 --force' in str(e.value)


def test_nan_in_file_is_rejected(tmp_path):
    d = str(tmp_path)
    out = make_dataset('pointmaze-medium-stitch-v0', d, episodes=2, show_progress=False)
    with np.load(out['paths'][0]) as f:
        arrays = {k: f[k] for k in f.files}
    arrays['observations'][5, 0] = np.nan
    np.savez(out['paths'][0], **arrays)
    with pytest.raises(UserError, match='NaN'):
        files.load_pair('pointmaze-medium-stitch-v0', d)


def test_crash_while_saving_leaves_no_loadable_file(tmp_path, monkeypatch):
    d = str(tmp_path)
    real = np.savez_compressed
    calls = []

    def crash_on_train_file(f, **arrays):
        calls.append(1)
        if len(calls) == 2:  # the val file is written first; die while writing the train file
            f.write(b'PK\x03\x04 half a zip')
            raise OSError('disk full')
        real(f, **arrays)

    monkeypatch.setattr(np, 'savez_compressed', crash_on_train_file)
    with pytest.raises(OSError):
        make_dataset('pointmaze-medium-stitch-v0', d, episodes=2, show_progress=False)
    train_path, _ = dataset_paths('pointmaze-medium-stitch-v0', d)
    assert not os.path.exists(train_path)
    assert not [p for p in os.listdir(d) if p.endswith('.partial')]
    assert not files.exists('pointmaze-medium-stitch-v0', d)


def test_killed_generation_leaves_no_loadable_file(tmp_path):
    d = str(tmp_path)
    code = (
        'from mcplanner.data.make import make_dataset; '
        f'make_dataset("pointmaze-medium-navigate-v0", {d!r}, episodes=200, show_progress=False)'
    )
    proc = subprocess.Popen([sys.executable, '-c', code])
    time.sleep(6)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    train_path, val_path = dataset_paths('pointmaze-medium-navigate-v0', d)
    assert not os.path.exists(train_path)
    with pytest.raises(Exception):  # noqa: B017  (ogbench would try to download: any failure is fine)
        ogbench.load_dataset(train_path)


@pytest.mark.parametrize('umask, mode', [(0o022, 0o644), (0o027, 0o640)], ids=['umask-022', 'umask-027'])
def test_atomic_writes_get_the_mode_a_plain_open_gives(tmp_path, umask, mode):
    from mcplanner import storage

    old = os.umask(umask)
    try:
        storage.write_json(tmp_path / 'a.json', {'x': 1})
        with open(tmp_path / 'plain.json', 'w'):
            pass
    finally:
        os.umask(old)
    modes = [os.stat(tmp_path / name).st_mode & 0o777 for name in ('a.json', 'plain.json')]
    assert modes == [mode, mode]
    assert storage.read_json(tmp_path / 'a.json') == {'x': 1}
