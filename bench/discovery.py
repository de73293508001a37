"""How long discovery takes: from starting two rclpy processes to a matched publisher/subscriber.

Each repeat claims a free ROS domain, starts a talker and a listener process at the same moment
(or the listener `--stagger` seconds later) and records, in each process, the wall-clock time
(CLOCK_REALTIME, shared by the processes and the namespaces of one machine) when

    imported   `rclpy` and the message package are imported (Python start-up),
    node       its node and its publisher/subscription exist (the DDS participant is up),
    matched    its publisher sees a subscription / its subscription sees a publisher,
    first      (listener) the first message arrived (the talker publishes every 10 ms).

It prints, per repeat, the time from the start of the processes (the talker's, with
`--stagger`) to both sides matched (`start_to_matched`), the time from the later of the two
nodes to both matched (`node_to_matched`, discovery itself) and to the first message, and
each side's match after the listener's node. It is a benchmark, not a test: it asserts nothing.

    cd /work/main && . ./env.sh && python bench/discovery.py     # both set-ups, 5 repeats
    python bench/discovery.py --setup two-hosts --repeats 10
    python bench/discovery.py --stagger 2      # the listener joins 2 s after the talker

Set-ups (docs/lab-network.md):

    one-host    both processes on this host, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (what
                `airspring run` and the test suite use)
    two-hosts   two network namespaces joined by a veth pair (root and iproute2 needed), each
                process in one, LOCALHOST + ROS_STATIC_PEERS=<the other> + UDPv4 only: the
                static-peers configuration recommended for lab PCs

The last line of output is one JSON object: per set-up the repeats' figures, their median and
maximum (and, two-hosts, the bytes that crossed the veth), the load average before the first
and after the last repeat, and `cpus`.

Peers (`--peers N`, N > 2; one host): N processes started 50 ms apart, as `airspring run`
starts a test's nodes, each with a publisher and a subscription on one topic, each waiting
until both have matched all N (its own included). Per repeat: the time from the first start to
every process matched (`start_to_all_matched`) and from the last process's node to then
(`last_node_to_all_matched`). `--profile none` runs them without airspring's Fast DDS profile
(isolation.DISCOVERY_PROFILE: a participant re-announces itself every 0.5 s, not every 3 s):

    python bench/discovery.py --peers 6 --repeats 5 --profile airspring
    python bench/discovery.py --peers 6 --repeats 5 --profile none
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

T0 = time.time()  # as early as possible in the role process: before importing rclpy


def role(kind: str, seconds: float) -> None:
    """Talk or listen on `discovery_probe` until matched (and, for the listener, the first
    message), at most `seconds`; print one JSON line of the times."""
    import rclpy
    from std_msgs.msg import UInt32
    times = {'process': T0, 'imported': time.time()}
    rclpy.init()
    node = rclpy.create_node(f'discovery_{kind}')
    got = []
    if kind == 'talk':
        pub = node.create_publisher(UInt32, 'discovery_probe', 10)
        node.create_timer(0.01, lambda: pub.publish(UInt32(data=len(got))))
        matched = pub.get_subscription_count
    else:
        sub = node.create_subscription(UInt32, 'discovery_probe',
                                       lambda m: got.append(time.time()), 10)
        matched = sub.get_publisher_count
    times['node'] = time.time()
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.001)
        if 'matched' not in times and matched() > 0:
            times['matched'] = time.time()
        if 'matched' in times and (kind == 'talk' or got):
            break
    if got:
        times['first'] = got[0]
    if kind == 'talk':  # keep publishing until the listener, done, has gone (at most 5 s)
        end = time.monotonic() + min(seconds, 5.0)
        while time.monotonic() < end and matched() > 0:
            rclpy.spin_once(node, timeout_sec=0.01)
    print(json.dumps(times), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


def mesh_role(peers: int, seconds: float) -> None:
    """One of `peers` processes: a publisher and a subscription on `discovery_mesh`, until both
    have matched all `peers` (or `seconds`); print one JSON line of the times, then wait for
    stdin to close (the others still count this process)."""
    import rclpy
    from std_msgs.msg import UInt32
    rclpy.init()
    node = rclpy.create_node(f'discovery_mesh_{os.getpid()}')
    pub = node.create_publisher(UInt32, 'discovery_mesh', 10)
    sub = node.create_subscription(UInt32, 'discovery_mesh', lambda m: None, 10)
    times = {'process': T0, 'node': time.time()}
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if pub.get_subscription_count() >= peers and sub.get_publisher_count() >= peers:
            times['matched'] = time.time()
            break
        time.sleep(0.002)
    print(json.dumps(times), flush=True)
    sys.stdin.read()
    node.destroy_node()
    rclpy.try_shutdown()


def mesh_repeat(peers: int, seconds: float, profile: bool) -> dict:
    from airspring_integrator.isolation import DISCOVERY_PROFILE, PROFILE_VARIABLE, claim_domain
    claim = claim_domain()
    try:
        env = claim.env(localhost_only=True)
        env.pop('ROS_STATIC_PEERS', None)
        env.pop(PROFILE_VARIABLE, None)
        if profile:  # the package's, even where a lab's own is set
            env[PROFILE_VARIABLE] = str(DISCOVERY_PROFILE)
        t0 = time.time()
        procs = []
        for _ in range(peers):
            procs.append(subprocess.Popen([sys.executable, __file__, '--role', 'mesh', '--peers',
                                           str(peers), '--seconds', str(seconds)], env=env,
                                          stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                          text=True))
            time.sleep(0.05)
        times = [json.loads(p.stdout.readline()) for p in procs]
        for p in procs:
            p.communicate(timeout=30)
    finally:
        claim.release()
    if any('matched' not in t for t in times):
        return {'matched': False, 'times': times}
    last = max(t['matched'] for t in times)
    return {'matched': True, 'start_to_all_matched': last - t0,
            'last_node_to_all_matched': last - max(t['node'] for t in times)}


def sh(*cmd, check=True):
    return subprocess.run(cmd, capture_output=True, text=True, check=check, timeout=30)


class TwoHosts:
    """Two network namespaces joined by a veth pair, named after the claimed domain."""

    def __init__(self, domain: int):
        self.ns = {s: f'asdisc{domain}{s}' for s in 'ab'}
        self.dev = {s: f'asdv{domain}{s}' for s in 'ab'}
        self.ip = {s: f'10.234.{domain}.{i}' for i, s in ((1, 'a'), (2, 'b'))}

    def __enter__(self):
        self.__exit__()
        for s in 'ab':
            sh('ip', 'netns', 'add', self.ns[s])
        sh('ip', 'link', 'add', self.dev['a'], 'type', 'veth', 'peer', 'name', self.dev['b'])
        for s in 'ab':
            sh('ip', 'link', 'set', self.dev[s], 'netns', self.ns[s])
            sh('ip', '-n', self.ns[s], 'addr', 'add', f'{self.ip[s]}/24', 'dev', self.dev[s])
            sh('ip', '-n', self.ns[s], 'link', 'set', 'lo', 'up')
            sh('ip', '-n', self.ns[s], 'link', 'set', self.dev[s], 'up')
        return self

    def __exit__(self, *exc):
        for s in 'ab':
            sh('ip', 'netns', 'del', self.ns[s], check=False)

    def rx_bytes(self, side: str) -> int:
        """Bytes received on `side`'s veth: the traffic that crossed the link."""
        return int(sh('ip', 'netns', 'exec', self.ns[side], 'cat',
                      f'/sys/class/net/{self.dev[side]}/statistics/rx_bytes').stdout)

    def command(self, side: str, env: dict) -> tuple:
        other = 'b' if side == 'a' else 'a'
        env = dict(env, ROS_STATIC_PEERS=self.ip[other], FASTDDS_BUILTIN_TRANSPORTS='UDPv4')
        return ['ip', 'netns', 'exec', self.ns[side]], env


def one_repeat(setup: str, seconds: float, stagger: float = 0.0) -> dict:
    from airspring_integrator.isolation import claim_domain
    claim = claim_domain()
    try:
        env = claim.env(localhost_only=True)
        env.pop('ROS_STATIC_PEERS', None)
        hosts = TwoHosts(claim.domain_id) if setup == 'two-hosts' else None
        if hosts:
            hosts.__enter__()
        try:
            cmds = {}
            for side, kind in (('a', 'listen'), ('b', 'talk')):
                prefix, side_env = hosts.command(side, env) if hosts else ([], env)
                cmds[kind] = (prefix + [sys.executable, __file__, '--role', kind,
                                        '--seconds', str(seconds)], side_env)
            t0 = time.time()
            procs = {}
            for k in ('talk', 'listen'):
                c, e = cmds[k]
                procs[k] = subprocess.Popen(c, env=e, stdout=subprocess.PIPE, text=True)
                if k == 'talk' and stagger:
                    time.sleep(stagger)
            out = {k: p.communicate(timeout=seconds + 60)[0] for k, p in procs.items()}
            link_bytes = hosts.rx_bytes('a') + hosts.rx_bytes('b') if hosts else None
        finally:
            if hosts:
                hosts.__exit__()
    finally:
        claim.release()
    times = {k: json.loads(v.strip().splitlines()[-1]) for k, v in out.items()}
    if any('matched' not in t for t in times.values()) or 'first' not in times['listen']:
        return {'matched': False, 'times': times}
    both_matched = max(t['matched'] for t in times.values())
    both_nodes = max(t['node'] for t in times.values())
    return {'matched': True,
            'start_to_matched': both_matched - t0,
            'start_to_nodes': both_nodes - t0,
            'node_to_matched': both_matched - both_nodes,
            'node_to_first_message': times['listen']['first'] - both_nodes,
            'talker_matched_after_listener_node': times['talk']['matched']
            - times['listen']['node'],
            'listener_matched_after_listener_node': times['listen']['matched']
            - times['listen']['node'],
            'link_bytes': link_bytes}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--setup', default='one-host,two-hosts',
                        help='comma-separated: one-host, two-hosts (default both)')
    parser.add_argument('--repeats', type=int, default=5)
    parser.add_argument('--seconds', type=float, default=30.0,
                        help='give up on a repeat after this long [s]')
    parser.add_argument('--stagger', type=float, default=0.0,
                        help='start the listener this long after the talker [s] (default 0)')
    parser.add_argument('--peers', type=int, default=2,
                        help='more than 2: that many processes on this host, all matched to '
                             'all (the peers set-up; see above)')
    parser.add_argument('--profile', choices=('airspring', 'none'), default='airspring',
                        help="with --peers: airspring's Fast DDS profile or none")
    parser.add_argument('--role', choices=('talk', 'listen', 'mesh'), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.role == 'mesh':
        mesh_role(args.peers, args.seconds)
        return
    if args.role:
        role(args.role, args.seconds)
        return
    if args.peers > 2:
        return mesh_main(args)
    setups = args.setup.split(',')
    if 'two-hosts' in setups and os.geteuid() != 0:
        raise SystemExit('two-hosts needs root (network namespaces); use --setup one-host')
    result = {'cpus': os.cpu_count(), 'date': time.strftime('%Y-%m-%d %H:%M'),
              'repeats': args.repeats, 'stagger': args.stagger,
              'loadavg_start': os.getloadavg()}
    print(f'load average at start: {result["loadavg_start"]}', flush=True)
    for setup in setups:
        runs = []
        for n in range(args.repeats):
            r = one_repeat(setup, args.seconds, args.stagger)
            runs.append(r)
            if r['matched']:
                print(f'{setup} #{n + 1}: start->matched {r["start_to_matched"]:.3f} s, '
                      f'start->nodes {r["start_to_nodes"]:.3f} s, nodes->matched '
                      f'{r["node_to_matched"]:.3f} s, nodes->first message '
                      f'{r["node_to_first_message"]:.3f} s (talker matched '
                      f'{r["talker_matched_after_listener_node"]:+.3f} s, listener '
                      f'{r["listener_matched_after_listener_node"]:+.3f} s after the '
                      'listener\'s node)'
                      + (f', {r["link_bytes"]} bytes over the veth' if r['link_bytes'] else ''),
                      flush=True)
            else:
                print(f'{setup} #{n + 1}: not matched within {args.seconds} s', flush=True)
        ok = [r for r in runs if r['matched']]
        summary = {'unmatched': len(runs) - len(ok)}
        if setup == 'two-hosts':
            summary['link_bytes'] = [r['link_bytes'] for r in ok]
        for key in ('start_to_matched', 'start_to_nodes', 'node_to_matched',
                    'node_to_first_message', 'talker_matched_after_listener_node',
                    'listener_matched_after_listener_node'):
            values = [r[key] for r in ok]
            summary[key] = [round(v, 4) for v in values]
            if values:
                summary[key + '_median'] = round(statistics.median(values), 4)
                summary[key + '_max'] = round(max(values), 4)
        result[setup] = summary
    result['loadavg_end'] = os.getloadavg()
    print(json.dumps(result))


def mesh_main(args) -> None:
    from airspring_integrator.isolation import DISCOVERY_PROFILE
    result = {'cpus': os.cpu_count(), 'date': time.strftime('%Y-%m-%d %H:%M'),
              'peers': args.peers, 'profile': args.profile,
              'profile_file': str(DISCOVERY_PROFILE) if args.profile == 'airspring' else None,
              'repeats': args.repeats,
              'loadavg_start': os.getloadavg()}
    print(f'load average at start: {result["loadavg_start"]}', flush=True)
    runs = []
    for n in range(args.repeats):
        r = mesh_repeat(args.peers, args.seconds, args.profile == 'airspring')
        runs.append(r)
        if r['matched']:
            print(f'{args.peers} peers, profile {args.profile}, #{n + 1}: start->all matched '
                  f'{r["start_to_all_matched"]:.3f} s, last node->all matched '
                  f'{r["last_node_to_all_matched"]:.3f} s', flush=True)
        else:
            print(f'#{n + 1}: not all matched within {args.seconds} s', flush=True)
    ok = [r for r in runs if r['matched']]
    result['unmatched'] = len(runs) - len(ok)
    for key in ('start_to_all_matched', 'last_node_to_all_matched'):
        values = [r[key] for r in ok]
        result[key] = [round(v, 4) for v in values]
        if values:
            result[key + '_median'] = round(statistics.median(values), 4)
            result[key + '_max'] = round(max(values), 4)
    result['loadavg_end'] = os.getloadavg()
    print(json.dumps(result))


if __name__ == '__main__':
    main()
