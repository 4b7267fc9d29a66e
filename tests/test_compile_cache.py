"""The persistent compilation cache: its folder follows MCPLANNER_COMPILE_CACHE, and compiled programs land there."""

import os

import jax

from mcplanner import compile_cache


def test_the_folder_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv(compile_cache.ENV, 'off')
    assert compile_cache.folder() is None and compile_cache.enable() is None
    monkeypatch.setenv(compile_cache.ENV, str(tmp_path))
    assert compile_cache.folder() == str(tmp_path)
    monkeypatch.delenv(compile_cache.ENV)
    assert compile_cache.folder() == os.path.join(os.path.expanduser('~'), '.cache', 'mcplanner', 'jax')


def test_the_sessions_programs_land_in_its_folder(tiny_run):
    folder = os.environ[compile_cache.ENV]  # tests/conftest.py enabled it for the session
    assert jax.config.jax_compilation_cache_dir == folder
    assert any(name.startswith('jit_update') for name in os.listdir(folder))  # the tiny run's training step
