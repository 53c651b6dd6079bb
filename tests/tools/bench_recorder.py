"""Benchmark recorder_node against dock_sim.bench.wrench_publisher and a bare take loop.

    ./dev run python tests/tools/bench_recorder.py [--count 50000] [--repeat 2]

Prints a table. Rows: a bare take loop (dock_sim.bench.take_loop, busy polling) keeping pace
with one publisher, and draining a reader queue filled while it held off; then recorder_node
with one or two publishers. Publishers run at full speed, with the contract's writer depth of
1000 or with a writer history as deep as the burst.
"""

from __future__ import annotations

import argparse
import signal
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from rosbags.highlevel import AnyReader

TESTS = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(TESTS))

from graph import Graph, NodeProcess  # noqa: E402

from dock_interfaces_py import names  # noqa: E402

CONTRACT_DEPTH = 1000
HELD = 5000


def last_json(process: NodeProcess, key: str) -> dict[str, Any]:
    lines = [ln for ln in process.json_lines() if key in ln]
    if not lines:
        raise RuntimeError(process.logs())
    return lines[-1]


def publisher(graph: Graph, namespace: str, count: int, depth: int) -> NodeProcess:
    return graph.start(f'pub{namespace.replace("/", "_")}', [
        sys.executable, '-m', 'dock_sim.bench.wrench_publisher', '--namespace', namespace,
        '--count', str(count), '--depth', str(depth)])


def bare_run(workdir: Path, count: int, depth: int, hold: bool) -> str:
    namespace = names.MODEL_NAMESPACES[0]
    topic = f'{namespace}/{names.WRENCH_TOPIC}'
    with Graph(workdir) as graph:
        argv = [sys.executable, '-m', 'dock_sim.bench.take_loop', topic, '--count', str(count),
                '--depth', str(max(count, CONTRACT_DEPTH)), '--idle', '2', '--busy']
        taker = graph.start('take_loop', [*argv, '--hold'] if hold else argv)
        pub = publisher(graph, namespace, count, depth)
        pub.wait(120)
        if hold:
            taker.popen.send_signal(signal.SIGUSR1)
        taker.wait(60)
        sent, got = last_json(pub, 'published'), last_json(taker, 'received')
    label = f'bare take, writer depth {depth}' + (', held' if hold else '')
    return (f'{label:<38}| {got["received"][topic]:>6}/{count} | publisher {sent["rate"]:>6.0f} | '
            f'taken {got["rate"]:>6.0f} msg/s')


def recorder_run(workdir: Path, count: int, depth: int, namespaces: tuple[str, ...]) -> str:
    bag = workdir / 'bag'
    with Graph(workdir) as graph:
        recorder = graph.start('recorder_node', [
            sys.executable, '-m', 'dock_sim.nodes.recorder_node', '--ros-args',
            '-p', f'output:={bag}'])
        pubs = [publisher(graph, ns, count, depth) for ns in namespaces]
        for pub in pubs:
            pub.wait(120)
        recorder.popen.send_signal(signal.SIGINT)
        recorder.wait(60)
        rates = [last_json(pub, 'published')['rate'] for pub in pubs]
    stamps: list[int] = []
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic.endswith(names.WRENCH_TOPIC)]
        stamps = [t for _, t, _ in reader.messages(connections=conns)]
    total = count * len(namespaces)
    span = (stamps[-1] - stamps[0]) / 1e9 if len(stamps) > 1 else float('nan')
    label = f'recorder, {len(namespaces)} pub(s), writer depth {depth}'
    return (f'{label:<38}| {len(stamps):>6}/{total} | publisher {sum(rates):>6.0f} | '
            f'recorded {len(stamps) / span:>6.0f} msg/s')


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--count', type=int, default=50_000)
    parser.add_argument('--repeat', type=int, default=2)
    opts = parser.parse_args()
    one, two = names.MODEL_NAMESPACES[:1], names.MODEL_NAMESPACES
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(opts.repeat):
            runs = [
                lambda d: bare_run(d, opts.count, CONTRACT_DEPTH, False),
                lambda d: bare_run(d, opts.count, opts.count, False),
                # Fast DDS holds at most 5000 samples per reader by default.
                lambda d: bare_run(d, HELD, HELD, True),
                lambda d: recorder_run(d, opts.count, CONTRACT_DEPTH, one),
                lambda d: recorder_run(d, opts.count, opts.count, one),
                lambda d: recorder_run(d, opts.count, opts.count, two),
            ]
            for i, run in enumerate(runs):
                print(run(Path(tmp) / f'{k}_{i}'), flush=True)
                time.sleep(0.5)
    return 0


if __name__ == '__main__':
    sys.exit(main())
