"""The workspace: packages in the ament index, executables where `ros2 run` looks, interfaces."""

import configparser
import pathlib
import subprocess

import pytest
from ament_index_python.packages import get_package_prefix, get_package_share_directory

from airspring_integrator.processes import NodeProcess, executable

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGES = ['airspring_msgs', 'airspring_core', 'airspring_integrator', 'airspring_rig_sim',
            'airspring_hw_bridge']
PYTHON_PACKAGES = PACKAGES[1:]


def declared_console_scripts(package):
    """console_scripts declared in src/<package>/setup.py (parsed, not imported)."""
    import ast

    tree = ast.parse((ROOT / 'src' / package / 'setup.py').read_text())
    scripts = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values):
                if isinstance(key, ast.Constant) and key.value == 'console_scripts':
                    scripts += [ast.literal_eval(e).split('=')[0].strip() for e in value.elts]
    return scripts


@pytest.mark.parametrize('package', PACKAGES)
def test_package_in_ament_index(package):
    prefix = pathlib.Path(get_package_prefix(package))
    assert (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / package).exists()
    share = pathlib.Path(get_package_share_directory(package))
    assert (share / 'package.xml').read_text().count(f'<name>{package}</name>') == 1


@pytest.mark.parametrize('package', PYTHON_PACKAGES)
def test_setup_cfg_installs_scripts_where_ros2_run_looks(package):
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / 'src' / package / 'setup.cfg')
    assert cfg['install']['install_scripts'] == f'$base/lib/{package}'
    assert cfg['develop']['script_dir'] == f'$base/lib/{package}'
    assert (ROOT / 'src' / package / 'resource' / package).exists()


# command-line tools, not long-running nodes: (package, executable)
TOOLS = {('airspring_integrator', 'airspring'), ('airspring_integrator', 'replay'),
         ('airspring_hw_bridge', 'device_sim')}
NODE_EXECUTABLES = [(p, s) for p in PYTHON_PACKAGES for s in declared_console_scripts(p)
                    if (p, s) not in TOOLS]


def test_every_package_declares_what_it_ships():
    # The CLI and at least one real node exist; later issues add the rest.
    # `airspring` is a plain script installed as it is (setup.py data_files; see
    # scripts/airspring), so that Ctrl-C is taken from its first statement.
    assert 'airspring' not in declared_console_scripts('airspring_integrator')
    assert executable('airspring_integrator', 'airspring').parent == \
        pathlib.Path(get_package_prefix('airspring_integrator')) / 'lib' / 'airspring_integrator'
    for node in [('airspring_rig_sim', 'pressure_controller'), ('airspring_rig_sim', 'rig'),
                 ('airspring_rig_sim', 'bellows'), ('airspring_integrator', 'integrator'),
                 ('airspring_integrator', 'recorder')]:
        assert node in NODE_EXECUTABLES


@pytest.mark.parametrize('package,name', NODE_EXECUTABLES)
def test_node_executable_starts_and_joins_the_graph(package, name, tmp_path):
    from rostest import ros_node, spin_until

    path = executable(package, name)
    assert path.parent == pathlib.Path(get_package_prefix(package)) / 'lib' / package
    table = tmp_path / 'table.csv'
    table.write_text('stroke_m,force_N,pressure_gauge_Pa\n0,0,2e5\n0.01,1000,2.1e5\n')
    required = {'recorder': ['-p', f'bag:={tmp_path / "bag"}'],
                'replay_rig': ['-p', f'replay_table:={table}'],
                # with its rig in the process a started test would finish and exit
                'integrator_sim_composed': ['-p', 'autostart:=false'],
                'integrator_sim_recorded': ['-p', 'autostart:=false',
                                            '-p', f'bag:={tmp_path / "bag"}'],
                # no device here either (see below)
                'integrator_hw_composed': ['-p', 'autostart:=false',
                                           '-p', 'autostart_lifecycle:=false']}
    if package == 'airspring_hw_bridge':
        # No device here: the lifecycle node starts unconfigured and waits for transitions.
        required[name] = ['-p', 'autostart_lifecycle:=false']
    from airspring_core import topology
    # The composed executables hold every node of the sim backend (and the integrator).
    sim = tuple(n for _, _, n in topology.BACKENDS['sim'])
    names = {'replay_rig': ('rig',), 'sim_composed': sim,
             'integrator_sim_composed': sim + ('integrator',),
             'integrator_sim_recorded': sim + ('integrator', 'recorder'),
             'integrator_hw_composed': ('rig', 'pressure_controller', 'integrator'),
             }.get(name, (name,))
    proc = NodeProcess(package, name, ros_args=required.get(name, []))
    try:
        with ros_node('probe_' + name) as (node, executor):
            seen = spin_until(executor, lambda: proc.poll() is not None
                              or set(names) <= set(node.get_node_names()), timeout=20.0)
            assert proc.poll() is None, f'{name} exited with {proc.poll()}'
            assert seen and set(names) <= set(node.get_node_names())
    finally:
        code = proc.stop()
    assert code in (0, -2), f'{name} did not stop cleanly on SIGINT: exit {code}'


@pytest.mark.parametrize('package,tool', sorted(TOOLS))
def test_cli_tools_run(package, tool):
    out = subprocess.run([str(executable(package, tool)), '--help'],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    if tool == 'airspring':
        for sub in ('curve', 'simulate', 'run', 'report', 'replay'):
            assert sub in out.stdout
