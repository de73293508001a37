"""Each package.xml against its package's imports, and its rosdep keys against rosdistro.

* Every third-party or ROS module a package's Python files import (every `import` statement,
  also those inside functions; setup.py excepted, it runs at build time) is declared with its
  rosdep key: as <depend> or <exec_depend> for the package's own code, also <test_depend> for
  its test/ directory.
* Every key a package.xml lists is a workspace package, a key of ros/rosdistro, or one that
  rosdistro does not have and the README's rosdep command skips (installed from PyPI).

The keys are data here, copied from ros/rosdistro at commit 8468e88ccd52 (2026-08-22), checked on
2026-12-16: `rosdep/python.yaml` for the python3-* keys, `jazzy/distribution.yaml` for the ROS
packages (released there as packages of the repositories rclpy, rcl_interfaces, common_interfaces,
ament_index, rosidl_defaults, ament_cmake). Re-check them when a dependency is added.
"""

import ast
import pathlib
import re
import sys
import xml.etree.ElementTree as ET

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
SRC = ROOT / 'src'
ROSDISTRO = 'ros/rosdistro 8468e88ccd52 (2026-08-22), checked 2026-12-16'

# rosdep/python.yaml at 8468e88 (each key there, with its Ubuntu rule).
PYTHON_KEYS = {
    'python3-numpy', 'python3-scipy', 'python3-yaml', 'python3-matplotlib',
    'python3-ruamel.yaml', 'python3-hypothesis', 'python3-pytest', 'python3-websockets',
    'python3-pymodbus',          # apt python3-pymodbus (Ubuntu's own, older than 3.16)
    'python3-pymodbus-pip',      # pip pymodbus (an alias, eol 2027-04-30)
    'python3-rosbags-pip',       # pip rosbags; there is no python3-rosbags
}
# jazzy/distribution.yaml at 8468e88: released ROS packages.
JAZZY_PACKAGES = {
    'rclpy', 'rcl_interfaces', 'lifecycle_msgs', 'std_msgs', 'std_srvs', 'ament_index_python',
    'rosidl_default_runtime', 'rosidl_default_generators', 'ament_cmake', 'ament_cmake_python',
    'builtin_interfaces',  # (released from rcl_interfaces with rcl_interfaces and lifecycle_msgs)
}
# Keys rosdistro does not define at 8468e88; the README's rosdep command skips them.
UNRELEASED_KEYS = {
    'python3-foxglove-sdk-pip': 'foxglove-sdk is on PyPI only (rosdistro releases '
                                'foxglove_bridge and foxglove_msgs, not the Python SDK)',
}
KNOWN_KEYS = PYTHON_KEYS | JAZZY_PACKAGES

# The module a Python file imports -> the rosdep key that provides it.
IMPORT_KEYS = {
    'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib', 'ruamel': 'python3-ruamel.yaml',
    'hypothesis': 'python3-hypothesis', 'pytest': 'python3-pytest',
    'websockets': 'python3-websockets', 'rosbags': 'python3-rosbags-pip',
    'pymodbus': 'python3-pymodbus-pip', 'foxglove': 'python3-foxglove-sdk-pip',
    'rclpy': 'rclpy', 'rcl_interfaces': 'rcl_interfaces', 'lifecycle_msgs': 'lifecycle_msgs',
    'std_msgs': 'std_msgs', 'std_srvs': 'std_srvs', 'ament_index_python': 'ament_index_python',
    'builtin_interfaces': 'builtin_interfaces',
    # workspace packages and the modules they install
    'airspring_core': 'airspring_core', 'airspring_msgs': 'airspring_msgs',
    'airspring_ros': 'airspring_msgs', 'airspring_integrator': 'airspring_integrator',
    'airspring_rig_sim': 'airspring_rig_sim', 'airspring_hw_bridge': 'airspring_hw_bridge',
}

PACKAGES = sorted(p.parent.name for p in SRC.glob('*/package.xml'))


def _declared(package):
    tree = ET.parse(SRC / package / 'package.xml').getroot()
    assert tree.findtext('name') == package

    def of(*tags):
        return {e.text.strip() for tag in tags for e in tree.iter(tag)}
    return {'run': of('depend', 'exec_depend'),
            'test': of('depend', 'exec_depend', 'test_depend'),
            'all': of('depend', 'exec_depend', 'test_depend', 'build_depend',
                      'buildtool_depend', 'build_export_depend')}


def _python_files(package):
    pkg = SRC / package
    files = [f for f in pkg.rglob('*.py') if f.name != 'setup.py'
             and not {'mutants', 'build', 'install'} & set(f.relative_to(pkg).parts)]
    test = [f for f in files if f.relative_to(pkg).parts[0] == 'test']
    return [f for f in files if f not in test], test


def _imports(files):
    """Top-level module names imported by `files`, with a file that imports each; modules of
    the standard library and the files' own directories left out."""
    local = {f.stem for f in files} | {f.parent.name for f in files}
    found = {}
    for f in files:
        for node in ast.walk(ast.parse(f.read_text(), str(f))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                top = name.split('.')[0]
                if top not in sys.stdlib_module_names and top not in local:
                    found.setdefault(top, f.relative_to(SRC))
    return found


def test_the_scan_sees_the_imports_it_must():
    """The scanner itself: the integrator's code imports rclpy, ruamel.yaml, rcl_interfaces and
    rosbags (the two the issue found missing among them), the core imports no ROS module."""
    run, _ = _python_files('airspring_integrator')
    assert {'rclpy', 'ruamel', 'rcl_interfaces', 'rosbags', 'numpy'} <= set(_imports(run))
    core, _ = _python_files('airspring_core')
    assert set(_imports(core)) == {'numpy', 'scipy'}


@pytest.mark.parametrize('package', PACKAGES)
def test_every_import_is_declared_with_its_rosdep_key(package):
    declared = _declared(package)
    run, test = _python_files(package)
    for kind, files in (('run', run), ('test', test)):
        for module, where in _imports(files).items():
            assert module in IMPORT_KEYS, \
                f'{where} imports {module}: add its rosdep key to IMPORT_KEYS and package.xml'
            key = IMPORT_KEYS[module]
            if key == package:
                continue
            assert key in declared[kind], \
                f'{where} imports {module}, but {package}/package.xml does not list {key} ' \
                f'as {"<depend>/<exec_depend>" if kind == "run" else "a dependency"}'


@pytest.mark.parametrize('package', PACKAGES)
def test_every_listed_key_is_known_to_rosdistro_or_skipped(package):
    for key in _declared(package)['all']:
        assert key in KNOWN_KEYS or key in PACKAGES or key in UNRELEASED_KEYS, \
            f'{package}/package.xml lists {key}, not a key of {ROSDISTRO}'


def test_drift_check_the_readmes_rosdep_command_skips_the_unreleased_keys():
    """Drift check (README wording): the stock-Jazzy rosdep command skips every key rosdistro
    does not have, and the pip-only keys."""
    text = (ROOT / 'README.md').read_text()
    match = re.search(r'--skip-keys "([^"]+)"', text)
    assert match, 'README.md has no rosdep --skip-keys command'
    skipped = set(match.group(1).split())
    assert set(UNRELEASED_KEYS) <= skipped
    listed = set().union(*(_declared(p)['all'] for p in PACKAGES))
    assert skipped <= listed, skipped - listed
