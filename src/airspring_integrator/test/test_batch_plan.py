"""`airspring batch` without processes: the plan, its names, the rows and the tables."""

import csv
import json
import math

import pytest

from airspring_integrator import batch


def test_the_plan_is_every_case_times_every_combination_last_vary_fastest():
    vary = batch.parse_vary(['damping=0,500', 'force=1e4,6000,7000'])
    tests = batch.plan(['paper-step-10kN', 'cases/my.own.yaml'], vary)
    assert len(tests) == 2 * 2 * 3
    assert [t.index for t in tests] == list(range(1, 13))
    assert tests[0].name == '001-paper-step-10kN-damping=0-force=1e4'
    assert tests[1].varied == (('damping', '0'), ('force', '6000'))
    assert tests[3].varied == (('damping', '500'), ('force', '1e4'))
    assert tests[6].name == '007-my.own-damping=0-force=1e4'  # a file's name without .yaml
    assert tests[6].case == 'cases/my.own.yaml'
    assert tests[6].sets(['dt=0.001']) == ['dt=0.001', 'damping=0', 'force=1e4']
    assert [t.name for t in batch.plan([], [])] == ['001-custom']


def test_a_name_keeps_to_safe_characters_and_its_length():
    long = batch.plan(['paper-step-10kN'], [('profile', ['/a b/' + 'x' * 300 + '.csv'])])[0]
    assert len(long.name) == batch.MAX_NAME
    assert long.name.startswith('001-paper-step-10kN-profile=_a_b_xxx')
    assert '/' not in long.name and ' ' not in long.name


@pytest.mark.parametrize('items, words', [
    (['damping=1,,2'], 'an empty value'),
    (['=1,2'], 'expects KEY=V1,V2'),
    (['damping=1', 'damping=2'], 'given twice'),
    (['damping=x'], "damping must be a number [N s/m], got 'x'"),
    (['dampng=1'], "unknown parameter 'dampng'"),
])
def test_bad_vary_items_are_refused_naming_the_key(items, words):
    with pytest.raises(batch.BatchError, match='--vary') as err:
        batch.parse_vary(items)
    assert words in str(err.value)


def test_a_key_in_both_set_and_vary_is_refused_a_corner_s_too(tmp_path):
    for key in ('damping', 'fl.damping'):
        vary = batch.parse_vary([f'{key}=1,2'])
        with pytest.raises(batch.BatchError, match=f'{key} is given in both --set and --vary'):
            batch.check(batch.plan(['full-car-bump'], vary), [f'{key}=3'], vary, tmp_path / 'b')
    assert not (tmp_path / 'b').exists()


def test_jobs_are_checked_and_default_to_the_cpus_at_most_64():
    assert 1 <= batch.default_jobs() <= batch.MAX_JOBS
    assert batch.validate_jobs(64) == 64
    for bad in (0, 65, -1):
        with pytest.raises(batch.BatchError, match=f'--jobs {bad}: .* 1..64'):
            batch.validate_jobs(bad)


def test_the_summary_is_the_last_json_object_of_the_output(tmp_path):
    out = tmp_path / 'out'
    out.write_text('a log line\n{"steps": 3}\nnoise {\n{"steps": 5, "final_state": "DONE"}\n')
    assert batch.read_summary(out) == {'steps': 5, 'final_state': 'DONE'}
    out.write_text('no summary\n[1, 2]\n')
    assert batch.read_summary(out) == {}
    assert batch.read_summary(tmp_path / 'missing') == {}


def test_a_row_holds_the_figures_a_vehicle_s_per_corner():
    t = batch.plan(['full-car-bump'], [('damping', ['900'])])[0]
    summary = {'final_state': 'DONE', 'test_finished': True, 'record_complete': True,
               'reason': '', 'steps': 100, 'travel_peak': {'fl': 0.03, 'rr': 0.031},
               'series': {'t': [0.0]}, 'limit_events': [], 'bag': 'b/bag', 'exit_code': 0}
    row = batch._row(t, 0, summary, 2.5, None)
    assert row['test'] == t.name and row['damping'] == '900' and row['wall_s'] == 2.5
    assert row['travel_peak.fl'] == 0.03 and row['travel_peak.rr'] == 0.031
    assert row['steps'] == 100
    assert not {'series', 'limit_events', 'bag', 'travel_peak'} & set(row)
    assert batch.exit_code([row]) == 0


def test_a_run_without_a_summary_is_a_failed_row_with_its_last_words(tmp_path):
    t = batch.plan(['paper-step-10kN'], [])[0]
    log = tmp_path / 'log'
    log.write_text('airspring: run directory x\nairspring: error: the recorder died\n\n')
    row = batch._row(t, 0, {}, 1.0, log)
    assert row['final_state'] == 'FAILED'
    assert row['reason'] == 'airspring: error: the recorder died'
    assert batch.exit_code([row]) == 1  # exit 0 without a summary is no finished test
    row = batch._row(t, 1, {}, 1.0, tmp_path / 'none')
    assert row['reason'] == 'airspring run exited with code 1'
    row = batch._row(t, None, {}, None, log)
    assert row['final_state'] == batch.NOT_STARTED and batch.exit_code([row]) == 1
    assert batch.exit_code([]) == 1


def test_the_tables_hold_every_row_s_columns_and_are_rewritten_whole(tmp_path):
    rows = [{'test': 'a', 'x': 1.5, 'ok': True, 'p': math.nan},
            {'test': 'b', 'x': 2.0, 'ok': False, 'q': {'fl': 1}}]
    batch.write_tables(tmp_path, rows[:1])
    batch.write_tables(tmp_path, rows)
    with open(tmp_path / 'batch.csv', newline='') as f:
        table = list(csv.reader(f))
    assert table == [['test', 'x', 'ok', 'p', 'q'], ['a', '1.5', 'true', '', ''],
                     ['b', '2.0', 'false', '', "{'fl': 1}"]]
    assert [r['test'] for r in json.loads((tmp_path / 'batch.json').read_text())] == ['a', 'b']
    assert sorted(p.name for p in tmp_path.iterdir()) == ['batch.csv', 'batch.json']
