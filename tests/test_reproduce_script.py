"""scripts/reproduce.sh's command sequence, run against a stand-in `mcplanner` that records its arguments."""

import os
import subprocess

import pytest

SCRIPT = os.path.join(os.path.dirname(__file__), '..', 'scripts', 'reproduce.sh')
STUB = """#!/bin/bash
echo "$*" >> "$CALLS"
if [ "$1" = eval ]; then
  while [ $# -gt 0 ]; do [ "$1" = --out ] && out=$2; shift; done
  mkdir -p "$out" && echo '{}' > "$out/results.json"
fi
"""


def _calls(tmp_path, *args):
    """The mcplanner commands that `scripts/reproduce.sh ARGS` runs with RUNS=tmp_path/runs."""
    bin_dir, calls = tmp_path / 'bin', tmp_path / 'calls'
    bin_dir.mkdir(exist_ok=True)
    (bin_dir / 'mcplanner').write_text(STUB)
    (bin_dir / 'mcplanner').chmod(0o755)
    calls.unlink(missing_ok=True)
    env = {**os.environ, 'PATH': f'{bin_dir}:{os.environ["PATH"]}', 'RUNS': str(tmp_path / 'runs'), 'CALLS': str(calls)}
    subprocess.run(['bash', SCRIPT, *args], env=env, check=True, capture_output=True)
    return [line.split()[:3] for line in calls.read_text().splitlines()]


def test_antmaze_trains_the_expert_first_then_resumes_it_then_skips_it(tmp_path):
    runs = tmp_path / 'runs'
    first = _calls(tmp_path, 'antmaze-medium-navigate-v0', '0')
    assert first[0] == ['expert', 'train', 'ant'] and first[1] == ['data', 'make', 'antmaze-medium-navigate-v0']
    assert '--resume' not in (tmp_path / 'calls').read_text().splitlines()[0]
    (runs / 'experts' / 'ant' / 'checkpoints' / '281600').mkdir(parents=True)  # a killed expert's last checkpoint
    assert _calls(tmp_path, 'antmaze-medium-navigate-v0', '0')[0] == ['expert', 'train', 'ant']
    assert '--resume' in (tmp_path / 'calls').read_text().splitlines()[0]
    (runs / 'experts' / 'ant' / 'checkpoints' / '307200').mkdir()
    assert _calls(tmp_path, 'antmaze-medium-navigate-v0', '0')[0] == ['data', 'make', 'antmaze-medium-navigate-v0']


@pytest.mark.parametrize('name', ['pointmaze-medium-navigate-v0', 'cube-single-play-v0'])
def test_other_datasets_need_no_expert(tmp_path, name):
    calls = _calls(tmp_path, name, '0', '1')
    assert calls[0] == ['data', 'make', name] and [c[0] for c in calls].count('train') == 2
    assert calls[-1][:2] == ['report', '--merge']
