"""Starting the test graph's node processes from a test, in the session's ROS domain."""

import contextlib
import pathlib

from airspring_core import topology
from airspring_integrator import config
from airspring_integrator.processes import NodeProcess

SIM_NODES = tuple((pkg, exe) for pkg, exe, _ in topology.BACKENDS['sim'])


def log_tails(tmp: pathlib.Path, lines: int = 8) -> str:
    """The last `lines` lines of each node log in `tmp`, for an assertion's message: what the
    nodes said when a test's condition did not come."""
    parts = []
    for log in sorted(tmp.glob('*.log')):
        tail = log.read_text(errors='replace').splitlines()[-lines:]
        parts.append(f'--- {log.name}\n' + '\n'.join(tail))
    return '\n'.join(parts)


@contextlib.contextmanager
def graph(tmp: pathlib.Path, case: str, sets=None, integrator=True, wait_for=('probe',),
          before_integrator=None, node_args=None):
    """Recorder, sim rig nodes and (optionally) the integrator; yields a dict of processes.

    The parameters are written to tmp/case.yaml; the bag goes to tmp/bag. The integrator also
    waits for the nodes named in `wait_for` (the test's own probe node) before it starts.
    `before_integrator(procs)` runs once the other nodes are started and before the integrator
    is (e.g. until the probe's subscriptions have matched the rig's publishers: the integrator
    sees the probe's node, not what the probe has matched). `node_args` maps a sim node's
    executable to ROS arguments of its own, after the parameter file.
    """
    params = config.test_parameters(case, extra=sets or {})
    case_file = tmp / 'case.yaml'
    config.write_case(params, case_file)
    procs = {}
    logs = []

    def start(pkg, exe, *extra):
        log = open(tmp / f'{exe}.log', 'w')
        logs.append(log)
        procs[exe] = NodeProcess(pkg, exe, ros_args=['--params-file', str(case_file), *extra],
                                 log=log)
        return procs[exe]

    try:
        start('airspring_integrator', 'recorder', '-p', f'bag:={tmp / "bag"}')
        for pkg, exe in SIM_NODES:
            start(pkg, exe, *(node_args or {}).get(exe, ()))
        if before_integrator is not None:
            before_integrator(procs)
        if integrator:
            start('airspring_integrator', 'integrator', '-p',
                  'wait_for_nodes:=' + ','.join((*(name for _, _, name in topology.BACKENDS['sim']),
                                                 'recorder', *wait_for)))
        yield procs
    finally:
        for name, p in procs.items():
            if name not in ('recorder', 'integrator'):
                p.stop()
        if 'integrator' in procs:
            procs['integrator'].stop()
        procs['recorder'].stop(grace=5.0)
        for log in logs:
            log.close()
