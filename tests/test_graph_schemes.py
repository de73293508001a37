"""`airspring run` drives any registered scheme through the node graph (real processes, real DDS,
a real bag): alpha-OS on the paper case commands the strokes of its pure simulation, and so does
the explicit scheme on the quarter car; the explicit scheme above omega dt = 2 and a vehicle above
its Eq. 28 bound are refused before anything starts (vehicles through the graph:
test_vehicle_graph.py)."""

import json

import numpy as np
import pytest

from airspring_core.comfort import energy_balance
from airspring_core.experiment import StructureExperiment
from airspring_integrator import config
from airspring_integrator.bag import bag_series, specimen_series
from test_graph import airspring

SETS = ('scheme=alpha_os', 'alpha=-0.1', 'duration=0.05')


def test_alpha_os_through_the_graph_commands_the_simulated_strokes(tmp_path):
    args = ['run', '--case', 'paper-step-10kN', '--bag', str(tmp_path / 'bag'), '--json']
    for item in SETS:
        args += ['--set', item]
    out = airspring(*args, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    series = bag_series(tmp_path / 'bag')
    assert series.parameters['scheme'] == 'alpha_os' and series.parameters['alpha'] == -0.1
    sim = StructureExperiment(config.test_parameters('paper-step-10kN', SETS)).simulate()
    assert len(series) == len(sim.t) == 51
    # noise off, the only difference is the regulator's 1 Pa settling band (about 1e-6 m)
    np.testing.assert_allclose(series.stroke_command, sim.command[:, 0], rtol=0.0, atol=1e-5)
    assert series.stroke_command.max() == pytest.approx(sim.command[:, 0].max(), rel=1e-4)


def test_explicit_newmark_runs_the_quarter_car_through_the_graph(tmp_path):
    """The central difference on the shipped quarter car, through real processes: it runs to
    the end under the default max_energy_error (1e-2), which its plain kinetic energy missed
    by 8 % at step 1 (docs/newmark-derivation.md, "Energy balance"), and its recorded commands
    are the simulation's."""
    sets = ('scheme=explicit_newmark', 'duration=0.2')
    args = ['run', '--case', 'quarter-car-iso8608-C', '--bag', str(tmp_path / 'bag'), '--json']
    for item in sets:
        args += ['--set', item]
    out = airspring(*args, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    run = json.loads(out.stdout)
    assert run['final_state'] == 'DONE' and run['steps'] == 200
    assert abs(run['energy_error_peak']) < 1e-12
    exp = StructureExperiment(config.test_parameters('quarter-car-iso8608-C', sets))
    sim = exp.simulate()
    rec = specimen_series(tmp_path / 'bag')
    assert rec.stroke_command.shape == sim.command.shape == (201, 1)
    np.testing.assert_allclose(rec.stroke_command, sim.command, rtol=0.0, atol=1e-5)
    plain = energy_balance(exp.structure, sim)  # without the scheme's stored energy
    assert abs(plain[1]) == pytest.approx(0.0815, abs=5e-4)


@pytest.mark.parametrize('sets, message', [
    (('scheme=explicit_newmark', 'dt=0.04', 'allow_coarse_dt=true'),
     'omega_max dt = 2.474 >= 2'),
    (('structure=quarter_car', 'dt=0.01'),
     'exceeds the Eq. 28 accuracy bound dt_max = 0.006276 s (0.1 x the shortest natural period '
     'of the quarter-car'),
])
def test_run_refuses_before_anything_starts(tmp_path, sets, message):
    args = ['run', '--case', 'paper-step-10kN', '--bag', str(tmp_path / 'bag')]
    for item in sets:
        args += ['--set', item]
    out = airspring(*args, cwd=tmp_path)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0]
    assert not (tmp_path / 'bag').exists()
