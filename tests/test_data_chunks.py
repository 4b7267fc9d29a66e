"""Chunked dataset generation: chunk sizes, a killed run resumed with only the missing chunks, several processes
giving the same bytes as one, a changed plan starting over."""

import os

import numpy as np
import pytest

from mcplanner.data import make
from mcplanner.data.chunks import ChunkFolder, chunk_sizes
from mcplanner.data.collect import chunk_seeds

NAME = 'pointmaze-medium-stitch-v0'  # 201-step episodes: cheap


def _arrays(path):
    with np.load(path) as f:
        return {k: f[k] for k in f.files}


def _assert_same_files(a, b):
    for pa, pb in zip(a['paths'], b['paths'], strict=True):
        fa, fb = _arrays(pa), _arrays(pb)
        assert sorted(fa) == sorted(fb)
        for k in fa:
            np.testing.assert_array_equal(fa[k], fb[k])


@pytest.fixture
def small_chunks(monkeypatch):
    """Chunks of 2 episodes, so that a few episodes make several chunks."""
    monkeypatch.setattr(make, 'chunk_sizes', lambda total, steps: [min(2, total - i) for i in range(0, total, 2)])


def test_chunk_sizes_cover_the_episodes():
    assert chunk_sizes(1100, 1001) == [19] * 57 + [17]
    assert chunk_sizes(5500, 201) == [99] * 55 + [55]
    assert chunk_sizes(1, 2001) == [1]
    assert chunk_sizes(550, 2001) == [9] * 61 + [1]


def test_chunks_draw_from_their_own_streams():
    a, b, c = chunk_seeds(0, 0), chunk_seeds(0, 1), chunk_seeds(0, 0)
    assert a[0] == c[0] and a[2] == c[2] and a[1].integers(1 << 30) == c[1].integers(1 << 30)
    assert a[0] != b[0] and a[2] != b[2]


def test_killed_run_resumes_with_the_missing_chunks(tmp_path, monkeypatch, small_chunks):
    whole = make.make_dataset(NAME, str(tmp_path / 'whole'), episodes=5, seed=4, show_progress=False)
    real, calls = make.collect_chunk, []

    def dies_on_the_third(spec, seed, index, count, *args, **kw):
        calls.append(index)
        if len(calls) == 3:
            raise KeyboardInterrupt  # the user's Ctrl-C, or any death between two chunks
        return real(spec, seed, index, count, *args, **kw)

    monkeypatch.setattr(make, 'collect_chunk', dies_on_the_third)
    d = str(tmp_path / 'resumed')
    with pytest.raises(KeyboardInterrupt):
        make.make_dataset(NAME, d, episodes=5, seed=4, show_progress=False)
    assert not os.path.exists(os.path.join(d, f'{NAME}.npz'))
    assert sorted(os.listdir(os.path.join(d, f'.{NAME}.chunks'))) == ['chunk_00000.npz', 'chunk_00001.npz', 'plan.json']
    calls.clear()
    out = make.make_dataset(NAME, d, episodes=5, seed=4, show_progress=False)
    assert calls == [2] and out['chunks_reused'] == 2  # 6 episodes (5 + 1 val): chunks 0, 1 kept, 2 collected
    _assert_same_files(whole, out)
    assert not os.path.exists(os.path.join(d, f'.{NAME}.chunks'))


def test_another_plan_does_not_reuse_chunks(tmp_path):
    folder = ChunkFolder(NAME, str(tmp_path), {'seed': 0, 'episodes': 6, 'chunks': [2, 2, 2], 'expert': None})
    folder.open()
    folder.save(0, {'observations': np.zeros((3, 2), np.float32)})
    assert ChunkFolder(NAME, str(tmp_path), dict(folder.plan)).open() == 1
    assert ChunkFolder(NAME, str(tmp_path), {**folder.plan, 'seed': 1}).open() == 0


def test_several_processes_write_the_same_dataset(tmp_path, small_chunks):
    one = make.make_dataset(NAME, str(tmp_path / 'one'), episodes=5, seed=2, show_progress=False, workers=1)
    two = make.make_dataset(NAME, str(tmp_path / 'two'), episodes=5, seed=2, show_progress=False, workers=2)
    assert two['workers'] == 2 and two['chunk_episodes'] == 2
    _assert_same_files(one, two)
    assert len(_arrays(one['paths'][0])['observations']) == 5 * 201


def test_workers_below_one_is_refused(tmp_path):
    with pytest.raises(ValueError, match='--workers'):
        make.make_dataset(NAME, str(tmp_path), episodes=2, show_progress=False, workers=0)
