"""One home per shared definition: the step gate, the test states, the validation helpers and the
graph topology are each defined once, in airspring_core, and every node and tool imports them.

Read from the sources (AST), so a copy that creeps back in fails here.
"""
import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
SRC = ROOT / 'src'


def tree(rel: str) -> ast.AST:
    return ast.parse((ROOT / rel).read_text(), rel)


def imports_from(rel: str) -> dict:
    """module -> names imported from it (anywhere in the file)."""
    out = {}
    for node in ast.walk(tree(rel)):
        if isinstance(node, ast.ImportFrom) and node.module:
            out.setdefault(node.module, set()).update(a.name for a in node.names)
        elif isinstance(node, ast.Import):
            for a in node.names:
                out.setdefault(a.name, set())
    return out


def defined_names(rel: str) -> set:
    return {n.name for n in ast.walk(tree(rel))
            if isinstance(n, (ast.FunctionDef, ast.ClassDef))}


def sources():
    """The project's Python files: not caches, nor mutmut's copy of the core (`mutants/`,
    git-ignored, left by `make mutation`)."""
    return sorted(p.relative_to(ROOT).as_posix() for d in ('src', 'bench', 'tests')
                  for p in (ROOT / d).rglob('*.py')
                  if '__pycache__' not in p.parts and 'mutants' not in p.parts)


# Every node and tool that answers a step.
STEP_ANSWERERS = [
    'src/airspring_rig_sim/airspring_rig_sim/rig_node.py',
    'src/airspring_rig_sim/airspring_rig_sim/bellows_node.py',
    'src/airspring_rig_sim/airspring_rig_sim/pressure_controller_node.py',
    'src/airspring_rig_sim/airspring_rig_sim/replay_rig_node.py',
    'src/airspring_hw_bridge/airspring_hw_bridge/bridge_node.py',
    'src/airspring_hw_bridge/airspring_hw_bridge/device_sim/simulator.py',
]


@pytest.mark.parametrize('rel', STEP_ANSWERERS)
def test_every_node_that_answers_a_step_uses_the_one_step_gate(rel):
    assert 'StepGate' in imports_from(rel).get('airspring_core.step_gate', set())


@pytest.mark.parametrize('rel', ['src/airspring_hw_bridge/airspring_hw_bridge/rig_node.py',
                                 'src/airspring_hw_bridge/airspring_hw_bridge/'
                                 'pressure_controller_node.py'])
def test_the_hardware_nodes_answer_through_the_bridge_gate(rel):
    source = (ROOT / rel).read_text()
    assert 'BridgeNode' in imports_from(rel)['airspring_hw_bridge.bridge_node']
    assert 'self.take(' in source


@pytest.mark.parametrize('rel', ['src/airspring_core/airspring_core/loop.py',
                                 'src/airspring_integrator/airspring_integrator/bag/series.py',
                                 'src/airspring_integrator/airspring_integrator/report.py',
                                 'src/airspring_integrator/airspring_integrator/run.py'])
def test_the_test_states_come_from_the_one_enum(rel):
    assert 'TestState' in imports_from(rel).get('airspring_core.states', set())


@pytest.mark.parametrize('rel', ['src/airspring_core/airspring_core/loads.py',
                                 'src/airspring_core/airspring_core/static.py',
                                 'src/airspring_core/airspring_core/schemes/newmark.py',
                                 'src/airspring_core/airspring_core/rig/regulator.py',
                                 'src/airspring_core/airspring_core/rig/rig_model.py',
                                 'src/airspring_core/airspring_core/specimens/bellows.py',
                                 'src/airspring_core/airspring_core/specimens/shell.py',
                                 'src/airspring_core/airspring_core/specimens/tabulated.py'])
def test_the_validation_helpers_come_from_the_one_module(rel):
    imported = imports_from(rel)
    assert 'airspring_core.validation' in imported or \
        'validation' in imported.get('airspring_core', set())


@pytest.mark.parametrize('rel', ['src/airspring_integrator/airspring_integrator/run.py',
                                 'src/airspring_integrator/airspring_integrator/integrator_node.py',
                                 'tests/graphs.py', 'bench/closed_loop.py'])
def test_run_tests_bench_and_readiness_check_read_the_one_topology(rel):
    assert 'topology' in imports_from(rel).get('airspring_core', set())


def test_each_definition_exists_once():
    owners = {'StepGate': 'src/airspring_core/airspring_core/step_gate.py',
              'TestState': 'src/airspring_core/airspring_core/states.py',
              'finite': 'src/airspring_core/airspring_core/validation.py',
              'positive': 'src/airspring_core/airspring_core/validation.py',
              'non_negative': 'src/airspring_core/airspring_core/validation.py',
              'QosSpec': 'src/airspring_core/airspring_core/topology.py',
              'declare': 'src/airspring_msgs/python/airspring_ros.py',
              'run_node': 'src/airspring_msgs/python/airspring_ros.py'}
    found = {name: [rel for rel in sources() if name in defined_names(rel)] for name in owners}
    assert found == {name: [rel] for name, rel in owners.items()}


def test_qos_policies_are_turned_into_rclpy_objects_in_one_place():
    users = [rel for rel in sources() if rel.startswith(('src/', 'bench/'))
             and any(w in (ROOT / rel).read_text()
                     for w in ('HistoryPolicy', 'ReliabilityPolicy', 'DurabilityPolicy'))]
    assert users == ['src/airspring_msgs/python/airspring_ros.py']


def test_no_copy_of_the_state_numbers():
    # the names tuple and `state in (4, 5)` that used to stand in for TestState
    offenders = [rel for rel in sources() if rel.startswith(('src/', 'bench/')) and (
        "'IDLE', 'RUNNING'" in (ROOT / rel).read_text()
        or 'state in (4, 5)' in (ROOT / rel).read_text())]
    assert offenders == []
