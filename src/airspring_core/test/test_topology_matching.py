"""The integrator's start condition on both ends of every step topic (topology.unmatched).

DDS matches a writer to a reader and the reader to the writer separately; each node reports
only its own side (airspring_ros.MatchReport). The reports below are those of one specimen's
sim graph, the counts as each node's endpoints would have them.
"""

import json

import pytest

from airspring_core import topology


def sdof_reports():
    """Integrator, recorder, rig, bellows and pressure controller, every end matched."""
    return {
        'integrator': {'publishes': {'/displacement_command': [2], '/pressure_setpoint': [2],
                                     '/status': [1]},
                       'subscribes': {'/reaction': [1], '/pressure': [1]}},
        'recorder': {'publishes': {'/status': [1]},
                     'subscribes': {'/displacement_command': [1], '/pressure_setpoint': [1],
                                    '/reaction': [1], '/pressure': [1],
                                    '/specimen/stroke': [1], '/specimen/force': [1],
                                    '/status': [2]}},
        'rig': {'publishes': {'/reaction': [2], '/specimen/stroke': [2]},
                'subscribes': {'/displacement_command': [1], '/specimen/force': [1]}},
        'bellows': {'publishes': {'/specimen/force': [2]},
                    'subscribes': {'/specimen/stroke': [1], '/pressure': [1]}},
        'pressure_controller': {'publishes': {'/pressure': [3]},
                                'subscribes': {'/pressure_setpoint': [1]}},
    }


def test_a_fully_matched_graph_awaits_nothing():
    assert topology.unmatched(sdof_reports()) == []


def test_a_rig_whose_reaction_writer_has_not_matched_the_recorder_yet_is_awaited():
    # The integrator sees the rig's writer (its reader matched it): only the rig knows that its
    # writer has matched 1 of the 2 readers (integrator and recorder).
    reports = sdof_reports()
    reports['rig']['publishes']['/reaction'] = [1]
    assert topology.unmatched(reports) == ['rig publishes /reaction: 1 of 2 readers matched']


def test_a_rig_whose_command_reader_has_not_matched_the_integrator_yet_is_awaited():
    reports = sdof_reports()
    reports['rig']['subscribes']['/displacement_command'] = [0]
    assert topology.unmatched(reports) == [
        'rig subscribes to /displacement_command: 0 of 1 writers matched']


def test_every_lagging_end_is_named_in_node_order():
    reports = sdof_reports()
    reports['pressure_controller']['publishes']['/pressure'] = [1]  # of integrator, recorder,
    reports['bellows']['subscribes']['/specimen/stroke'] = [0]       # bellows
    assert topology.unmatched(reports) == [
        'bellows subscribes to /specimen/stroke: 0 of 1 writers matched',
        'pressure_controller publishes /pressure: 1 of 3 readers matched']


def test_an_endpoint_of_a_node_that_does_not_report_is_not_awaited_but_counts_if_matched():
    # A stranger's command writer matched by the rig and the recorder: more than the reports
    # name, which is no reason to wait. (The counts are anonymous, so such a match can stand in
    # for a reported one: the limit the docstring states.)
    reports = sdof_reports()
    reports['rig']['subscribes']['/displacement_command'] = [2]
    reports['recorder']['subscribes']['/displacement_command'] = [2]
    assert topology.unmatched(reports) == []


def test_only_the_step_topics_are_awaited():
    reports = sdof_reports()
    reports['integrator']['publishes']['/status'] = [0]
    reports['recorder']['subscribes']['/status'] = [0]
    reports['rig']['publishes']['/limit_event'] = [0]
    reports['integrator']['subscribes']['/limit_event'] = [0]
    assert topology.unmatched(reports) == []


def test_a_specimen_namespace_s_step_topics_are_awaited_and_its_limit_events_are_not():
    reports = {'integrator': {'publishes': {'/fl/displacement_command': [1]},
                              'subscribes': {'/fl/limit_event': [0]}},
               'fl/rig': {'publishes': {'/fl/specimen/stroke': [0], '/fl/limit_event': [0]},
                          'subscribes': {'/fl/displacement_command': [1]}},
               'fl/bellows': {'subscribes': {'/fl/specimen/stroke': [0]}}}
    assert topology.unmatched(reports) == [
        'fl/bellows subscribes to /fl/specimen/stroke: 0 of 1 writers matched',
        'fl/rig publishes /fl/specimen/stroke: 0 of 1 readers matched']


def test_each_endpoint_of_a_node_counts_and_is_checked():
    # Two readers of /reaction in one node: the rig's writer needs both, and the second reader
    # that has matched nothing is named on its own.
    reports = {'integrator': {'subscribes': {'/reaction': [1, 0]}},
               'rig': {'publishes': {'/reaction': [1]}}}
    assert topology.unmatched(reports) == [
        'integrator subscribes to /reaction: 0 of 1 writers matched',
        'rig publishes /reaction: 1 of 2 readers matched']


def test_node_key_is_the_wait_for_nodes_name():
    assert topology.node_key('rig', '/') == 'rig'
    assert topology.node_key('rig', '') == 'rig'
    assert topology.node_key('rig', '/fl') == 'fl/rig'
    assert topology.node_key('rig', '/cell2/fl') == 'cell2/fl/rig'
    assert topology.specimen_node('fl', 'rig') == topology.node_key('rig', '/fl')


def test_the_step_topics_are_the_specimen_topics_but_limit_events():
    assert set(topology.STEP_TOPICS) == set(topology.SPECIMEN_TOPICS) - {topology.LIMIT_EVENT}
    assert len(topology.STEP_TOPICS) == 8
    assert all(topology.TOPIC_QOS[t] == topology.STEP_QOS for t in topology.STEP_TOPICS)


def test_a_reporting_node_that_is_not_awaited_counts_for_what_the_awaited_must_match():
    # A live view's readers of /reaction and /pressure: the rig's and the pressure
    # controller's writers must have matched them too, though the live view's own ends are
    # not checked (it is not among `nodes`).
    reports = sdof_reports()
    reports['live'] = {'subscribes': {'/reaction': [0], '/pressure': [1]}}
    awaited = [n for n in reports if n != 'live']
    assert topology.unmatched(reports, awaited) == [
        'pressure_controller publishes /pressure: 3 of 4 readers matched',
        'rig publishes /reaction: 2 of 3 readers matched']
    reports['rig']['publishes']['/reaction'] = [3]
    reports['pressure_controller']['publishes']['/pressure'] = [4]
    assert topology.unmatched(reports, awaited) == []
    assert topology.unmatched(reports) == [
        'live subscribes to /reaction: 0 of 1 writers matched']


def test_a_node_that_is_not_active_is_awaited_even_with_every_end_matched():
    reports = sdof_reports()
    reports['rig']['active'] = False
    reports['bellows']['active'] = True
    assert topology.unmatched(reports) == ['rig is not active']


def test_read_report_takes_a_report_and_names_what_is_wrong_with_another():
    good = {'node': 'fl/rig', 'active': True, 'publishes': {'/fl/reaction': [2]},
            'subscribes': {'/fl/displacement_command': [1, 0]}}
    assert topology.read_report(json.dumps(good)) == good
    assert topology.read_report('{"node": "live"}') == {'node': 'live', 'publishes': {},
                                                        'subscribes': {}}
    rig = '{"node": "rig", '
    for data, what in (('{', 'not JSON'), ('[1]', 'no "node" name'),
                       ('{"node": 3}', 'no "node" name'),
                       (rig + '"publishes": 5}', '"publishes" is not'),
                       (rig + '"subscribes": {"/reaction": []}}', '"subscribes" is not'),
                       (rig + '"subscribes": {"/reaction": [-1]}}', '"subscribes" is not'),
                       (rig + '"publishes": {"/reaction": [true]}}', '"publishes" is not'),
                       (rig + '"publishes": {"/reaction": [1.5]}}', '"publishes" is not'),
                       (rig + '"active": "yes"}', '"active" is not')):
        with pytest.raises(ValueError, match=what):
            topology.read_report(data)


def test_the_status_writer_must_match_every_waited_node_that_reads_the_status():
    # The recorder, a live view and `airspring run`'s monitor read it; the rig-side nodes and
    # a test's own probe (not a node of the graph's table) do not count.
    assert topology.status_readers(['rig', 'bellows', 'pressure_controller']) == 0
    assert topology.status_readers(['rig', 'recorder', 'probe']) == 1
    assert topology.status_readers(['fl/rig', 'fr/rig', 'recorder', 'live',
                                    topology.MONITOR]) == 3


def test_a_waited_node_is_known_by_its_base_name():
    # a corner's rig is a rig; a name outside the graph's table has no spec (it never reports)
    assert topology.node_spec('fl/rig') is topology.NODES['rig']
    assert topology.node_spec('rig') is topology.NODES['rig']
    assert topology.node_spec('cell2/fl/recorder') is topology.NODES['recorder']
    assert topology.node_spec('probe') is None
    assert topology.node_spec('fl/rig_side') is None
