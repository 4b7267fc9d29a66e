"""bench/ablations.py: the paper's ablation tables assembled from planners and sweep files, in its layout."""

import json
import os
import sys

import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', 'bench'))
from ablations import assemble, markdown, parse_row  # noqa: E402

DATASET = 'pointmaze-medium-navigate-v0'


def planners_file(tmp_path, name, rows, eval_seed=1, seeds=(0, 1)):
    data = {
        'dataset': DATASET,
        'eval_seed': eval_seed,
        'episodes_per_task': 50,
        'seeds': list(seeds),
        'planners': {
            k: {'overall_success_mean': m, 'overall_success_std': s, 'mean_length': 900.0, 'seeds': list(seeds)}
            for k, (m, s) in rows.items()
        },
    }
    (tmp_path / name).write_text(json.dumps(data))
    return str(tmp_path / name)


def sweep_file(tmp_path, rows, planning='paper'):
    data = {
        'dataset': DATASET,
        'eval_seed': 1,
        'episodes_per_task': 50,
        'planning': planning,
        'rows': [
            {
                'axis': a,
                'value': v,
                'overall_success_mean': m,
                'overall_success_std': 0.0,
                'per_seed': [m],
                'mean_length': 1.0,
            }
            for a, v, m in rows
        ],
    }
    (tmp_path / 'sweep.json').write_text(json.dumps(data))
    return str(tmp_path / 'sweep.json')


def test_rows_and_sweep_axes_fill_the_papers_tables(tmp_path):
    full = planners_file(tmp_path, 'full.json', {'as_published': (25.6, 2.8), 'routed': (98.8, 0.4)})
    two = planners_file(tmp_path, 'two.json', {'mcplanner2': (10.0, 1.0)})
    sweep = sweep_file(tmp_path, [('coarse_times', 2, 18.0), ('num_candidates', 4, 22.0), ('refine_steps', 0, 38.0)])
    result = assemble({'mcplanner': (full, None), 'mcplanner2': (two, None)}, [sweep])
    assert (result['dataset'], result['eval_seed'], result['episodes_per_task']) == (DATASET, 1, 50)
    t2 = result['tables']['table2']
    assert set(t2) == {'mcplanner', 'mcplanner2'}  # the rows given, no others invented
    assert (t2['mcplanner']['overall_success_mean'], t2['mcplanner']['seeds']) == (25.6, 2)  # Alg. 2's row
    assert t2['mcplanner']['source'] == f'{full}:as_published' and t2['mcplanner2']['source'] == f'{two}:mcplanner2'
    assert result['tables']['table5'] == {'mcplanner': t2['mcplanner']}
    assert result['tables']['table3']['2']['overall_success_mean'] == 18.0
    assert result['tables']['figure3']['4']['overall_success_mean'] == 22.0
    assert result['tables']['table6']['0']['overall_success_mean'] == 38.0
    assert result['paper']['table2'] == {'mcplanner': 86, 'mcplanner2': 67, 'no_ms': 79, 'no_ot': 81}
    text = markdown(result)
    assert '| ours | 25.6 +- 2.8 (2) | 10.0 +- 1.0 (2) | - | - |' in text
    assert '| paper | 86 | 67 | 79 | 81 |' in text


def test_files_of_other_episodes_a_missing_row_or_a_routed_sweep_are_refused(tmp_path):
    full = planners_file(tmp_path, 'full.json', {'as_published': (25.6, 2.8)})
    seed0 = planners_file(tmp_path, 'seed0.json', {'as_published': (30.0, 0.0)}, eval_seed=0)
    with pytest.raises(SystemExit, match='differ in'):
        assemble({'mcplanner': (full, None), 'no_ms': (seed0, None)}, [])
    with pytest.raises(SystemExit, match='has no mcplanner2 row'):
        assemble({'mcplanner2': (full, None)}, [])
    with pytest.raises(SystemExit, match='--planning paper'):
        assemble({}, [sweep_file(tmp_path, [('num_candidates', 1, 0.0)], planning='run')])
    with pytest.raises(SystemExit, match='LABEL one of'):
        parse_row('w/o_ms=F.json')
    assert parse_row('no_ot=F.json:routed') == ('no_ot', ('F.json', 'routed'))


def test_the_papers_ablation_figures_agree_with_its_table_1_where_they_are_the_full_model():
    from mcplanner.evaluation.reference import ABLATIONS, PUBLISHED

    for dataset, tables in ABLATIONS.items():
        full = PUBLISHED[dataset][0]
        assert (tables['table2'][0], tables['table3'][1], tables['table5'][0], tables['table6'][1]) == (full,) * 4
