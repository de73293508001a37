"""README claims that had no test of their own (docs/claims.md lists every claim and its test)."""

from test_failures import airspring, one_line_error


def test_table_file_is_refused_by_run_exactly_as_simulate_refuses_it(tmp_path):
    """README, exit code 2: "a parameter, a profile or table file (checked exactly as `simulate`
    checks it)". The profile has its test in tests/test_failures.py; this is the table's."""
    csv = tmp_path / 'bad.csv'
    csv.write_text('stroke_m,volume_m3\n-0.01,0.007\n0.0,abc\n0.01,0.005\n')
    sets = ['--case', 'paper-numatics', '--set', f'table={csv}']
    sim = airspring('simulate', *sets, cwd=tmp_path)
    run = airspring('run', *sets, '--bag', 'bag', cwd=tmp_path)
    assert sim.returncode == run.returncode == 2
    assert one_line_error(run.stderr) == one_line_error(sim.stderr)
    assert "'abc'" in one_line_error(run.stderr)
    assert sorted(p.name for p in tmp_path.iterdir()) == ['bad.csv']  # no bag, no run directory
