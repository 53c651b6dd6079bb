"""Bag analysis: decoding paths, per-run metrics against the core, outputs and bad input."""

from __future__ import annotations

import csv
import dataclasses
import json
import shutil
import subprocess
import sys
from dataclasses import fields, replace
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer

import dock_bags
from dock_interfaces_py import names
from dock_interfaces_py.markers import ScenarioMarker
from dock_interfaces_py.status import DockStatus
from dock_sim import cli
from dock_sim.analysis import analyze, measure, read_bag
from dock_sim.analysis.cdr import decode_wrenches, decode_wrenches_reference, encode_wrenches
from dock_sim.analysis.metrics import PAPER_PEAK_FORCE_N, Comparison, RunMetrics
from dock_sim.equivalence import COMPONENTS, compare_wrenches
from dock_sim.errors import BagError
from dock_sim.core.simulation import RunResult

DURATION = 2.0
# (storage, splits): one mcap file as Jazzy writes by default, split bags as the recorder does.
LAYOUTS = [('mcap', 1), ('mcap', 2), ('sqlite3', 3)]


@pytest.fixture(scope='module')
def runs() -> dict[str, dict[str, RunResult]]:
    return dock_bags.core_runs(DURATION)


@pytest.fixture(scope='module')
def messages(runs: dict[str, dict[str, RunResult]]) -> list[dock_bags.Message]:
    return dock_bags.messages(runs)


@pytest.fixture(scope='module')
def bags(tmp_path_factory: pytest.TempPathFactory,
         messages: list[dock_bags.Message]) -> dict[tuple[str, int], Path]:
    root = tmp_path_factory.mktemp('bags')
    return {(storage, splits): dock_bags.write_bag(root / f'{storage}_{splits}', messages,
                                                   storage, splits)
            for storage, splits in LAYOUTS}


@pytest.fixture(scope='module')
def analysis(bags: dict[tuple[str, int], Path], tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp('out') / 'report'
    return analyze(bags[('mcap', 1)], out), out


@pytest.mark.unit
@pytest.mark.parametrize('layout', LAYOUTS, ids=lambda x: f'{x[0]}x{x[1]}')
def test_fast_path_equals_reference_path(bags: dict[tuple[str, int], Path],
                                         layout: tuple[str, int]) -> None:
    fast = read_bag(bags[layout], fast=True)
    reference = read_bag(bags[layout], fast=False)
    assert set(fast.wrench) == {'equivalent', 'two_body'}
    for model, columns in fast.wrench.items():
        other = reference.wrench[model]
        assert len(columns) == 2 * int(round(DURATION / 0.001))
        assert columns.frame_ids == other.frame_ids == (names.PORT_FRAME,)
        for a, b in zip(columns, other):
            if isinstance(a, np.ndarray):
                assert a.dtype == b.dtype and np.array_equal(a, b)
            else:
                assert a == b


@pytest.mark.unit
def test_every_layout_reads_the_same(bags: dict[tuple[str, int], Path]) -> None:
    first = measure(read_bag(bags[LAYOUTS[0]]))
    for layout in LAYOUTS[1:]:
        assert measure(read_bag(bags[layout])).runs == first.runs


def _messages_with(frame_ids: list[str], little: list[bool]) -> list[bytes]:
    store = dock_bags.TYPESTORE
    t = dock_bags.T
    rng = np.random.default_rng(3)
    out = []
    for i, (frame, le) in enumerate(zip(frame_ids, little)):
        f, m = rng.normal(size=3), rng.normal(size=3)
        v = t['geometry_msgs/msg/Vector3']
        msg = t['geometry_msgs/msg/WrenchStamped'](
            header=t['std_msgs/msg/Header'](stamp=t['builtin_interfaces/msg/Time'](
                sec=i, nanosec=999_999_999 - i), frame_id=frame),
            wrench=t['geometry_msgs/msg/Wrench'](force=v(*f), torque=v(*m)))
        out.append(bytes(store.serialize_cdr(msg, names.WRENCH_TYPE, little_endian=le)))
    return out


@pytest.mark.unit
@pytest.mark.parametrize('frame_ids,little', [
    (['target_port'] * 5, [True] * 5),
    # Lengths 0..9 cross the 8-byte padding boundary: several raw lengths, and equal raw
    # lengths with different frame_id lengths.
    (['', 'a', 'ab', 'abc', 'abcd', 'abcde', 'abcdef', 'abcdefg', 'abcdefgh', 'abcdefghi'],
     [True] * 10),
    # Big-endian CDR (encapsulation 00 00) mixed with little-endian in one length group.
    (['target_port', 'target_port', 'x', 'target_port'], [True, False, False, True]),
    (['ünïcode', 'target_port', 'ünïcode'], [True, True, True]),
])
def test_fast_decoder_handles_layout_variants(frame_ids: list[str], little: list[bool]) -> None:
    raws = _messages_with(frame_ids, little)
    times = np.arange(len(raws), dtype=np.int64)
    fast = decode_wrenches(raws, times)
    reference = decode_wrenches_reference(raws, times, dock_bags.TYPESTORE)
    assert [fast.frame_id(i) for i in range(len(raws))] == frame_ids
    assert fast.frame_ids == reference.frame_ids
    for a, b in zip(fast, reference):
        assert np.array_equal(a, b) if isinstance(a, np.ndarray) else a == b


@pytest.mark.unit
def test_encoder_round_trips_through_rosbags() -> None:
    stamp = np.array([0, 1_500_000_000, 12_000_000_001], np.int64)
    force = np.arange(9.0).reshape(3, 3)
    raws = encode_wrenches(stamp, force, -force, names.PORT_FRAME)
    back = decode_wrenches_reference(raws, stamp, dock_bags.TYPESTORE)
    assert np.array_equal(back.stamp, stamp) and np.array_equal(back.force, force)
    assert np.array_equal(back.torque, -force) and back.frame_ids == (names.PORT_FRAME,)


@pytest.mark.unit
@pytest.mark.parametrize('raw,why', [
    (b'\x00\x01\x00\x00' + b'\x00' * 8, 'shorter'),
    (b'\x07\x07\x00\x00' + b'\x00' * 8 + b'\x01\x00\x00\x00' + b'\x00' * 60, 'encapsulation'),
    # frame_id length 200 cannot fit in a 76-byte message.
    (b'\x00\x01\x00\x00' + b'\x00' * 8 + b'\xc8\x00\x00\x00' + b'\x00' * 60, 'does not fit'),
])
def test_malformed_wrench_is_a_bag_error(raw: bytes, why: str) -> None:
    with pytest.raises(BagError, match=why):
        decode_wrenches([raw], [0], '/x/dock/wrench')


@pytest.mark.unit
def test_metrics_match_the_core(analysis, runs: dict[str, dict[str, RunResult]]) -> None:
    result, _ = analysis
    assert [s.name for s in result.scenarios] == [name for name, _ in dock_bags.SCENARIOS]
    rows = {(r.scenario, r.model): r for r in result.runs}
    assert len(rows) == 4
    for (scenario, model), row in rows.items():
        core = runs[scenario][model]
        # The analysis takes the peak of the bag's 1 ms samples; the core tracks it at every
        # inner step and its status carries that one. The samples meet the contact spike
        # (natural period 5.2 ms) within 1 - cos(pi / 5.2) of its top, never above it.
        assert 0.82 * core.peak_force <= row.peak_force_n <= core.peak_force
        assert row.status_peak_force_n == pytest.approx(core.peak_force, rel=1e-12)
        assert row.peak_force_time_s == pytest.approx(core.peak_force_time, abs=0.002)
        assert row.wrench_messages == row.wrench_published == core.steps
        assert row.captured is core.captured
        assert row.final_phase == core.phase
        assert row.dissipated_energy_j == pytest.approx(core.dissipated_energy, rel=1e-12)
        assert row.expected_dissipated_energy_j == pytest.approx(
            core.expected_dissipated_energy, rel=1e-12)
        assert row.frame_id == names.PORT_FRAME


@pytest.mark.unit
def test_equivalent_model_tracks_two_body_at_pitch_zero(analysis) -> None:
    result, _ = analysis
    by_scenario = {c.scenario: c for c in result.comparisons}
    case1 = by_scenario['case1']
    assert (case1.model, case1.reference) == ('equivalent', 'two_body')
    assert case1.samples_compared == int(round(DURATION / 0.001))
    assert case1.nrmse_axial <= 0.02
    assert case1.nrmse_magnitude <= 0.02
    # Pitched contact departs from the equivalent model more (docs/physics.md §2).
    assert by_scenario['case2'].nrmse_magnitude > case1.nrmse_magnitude


@pytest.mark.unit
def test_final_status_received_after_the_next_run_began(
        tmp_path: Path, messages: list[dock_bags.Message],
        runs: dict[str, dict[str, RunResult]]) -> None:
    # The recorder takes topics in separate callbacks: a final dock/status may be logged after
    # the same model's next run has begun. The status's run number still places it.
    topic = '/two_body/' + names.STATUS_TOPIC
    wrench = [m.log_time for m in messages if m.topic == '/two_body/' + names.WRENCH_TOPIC]
    second_start = next(t for prev, t in zip(wrench, wrench[1:]) if t - prev > 10_000_000)
    final = next(i for i, m in enumerate(messages) if m.topic == topic and any(
        kv.key == names.STATUS_KEY_PUBLISHED for kv in dock_bags.TYPESTORE.deserialize_cdr(
            m.data, names.STATUS_TYPE).values))
    assert messages[final].log_time < second_start
    moved = list(messages)
    moved[final] = dock_bags.Message(topic, second_start + 5_000_000, messages[final].data)
    moved.sort(key=lambda m: m.log_time)
    bag = dock_bags.write_bag(tmp_path / 'bag', moved)
    rows = {(r.scenario, r.model): r for r in measure(read_bag(bag)).runs}
    for scenario in ('case1', 'case2'):
        assert rows[(scenario, 'two_body')].dissipated_energy_j == pytest.approx(
            runs[scenario]['two_body'].dissipated_energy, rel=1e-12)


@pytest.mark.unit
@pytest.mark.parametrize('late', ['wrench', 'status'])
def test_statuses_are_placed_by_run_number_not_receive_time(
        tmp_path: Path, messages: list[dock_bags.Message],
        runs: dict[str, dict[str, RunResult]], late: str) -> None:
    # The recorder receives dock/status on a participant of its own, and the wrench stream is
    # flow-controlled: either can be logged late against the other. 'wrench': the second run's
    # wrenches are all logged after every one of its statuses. 'status': a lost status waits
    # for its writer's heartbeat, and it and the statuses after it (a reliable reader keeps
    # their order) are logged after the second run's first wrench.
    wrench_topic, status_topic = (f'/equivalent/{t}' for t in (names.WRENCH_TOPIC,
                                                              names.STATUS_TOPIC))
    wrench = [m.log_time for m in messages if m.topic == wrench_topic]
    second_start = next(t for prev, t in zip(wrench, wrench[1:]) if t - prev > 10_000_000)
    moved = []
    if late == 'wrench':
        last_status = max(m.log_time for m in messages if m.topic == status_topic)
        shift = last_status - second_start + 1_000_000
        for m in messages:
            lag = m.topic == wrench_topic and m.log_time >= second_start
            moved.append(dock_bags.Message(m.topic, m.log_time + shift * lag, m.data))
    else:
        held = 0
        for m in messages:
            if m.topic == status_topic and m.log_time <= second_start:
                held += 1
                m = dock_bags.Message(m.topic, second_start + 1_000_000 + held, m.data)
            moved.append(m)
        assert held >= 4  # the whole first run's statuses and the second's first ones
    moved.sort(key=lambda m: m.log_time)
    content = read_bag(dock_bags.write_bag(tmp_path / 'bag', moved))
    rows = {(r.scenario, r.model): r for r in measure(content).runs}
    for scenario, by_model in runs.items():
        for model, result in by_model.items():
            row = rows[(scenario, model)]
            assert row.dissipated_energy_j == pytest.approx(result.dissipated_energy, rel=1e-12)
            assert row.final_phase == result.phase
            assert row.wrench_published == row.wrench_messages == len(result.series.time)
            assert row.captured == (result.capture_time is not None)
    assert not content.partial, content.notes


@pytest.mark.unit
def test_two_publishers_of_one_name_are_flagged_not_split_into_bogus_runs(
        tmp_path: Path, messages: list[dock_bags.Message],
        runs: dict[str, dict[str, RunResult]]) -> None:
    # Two physics nodes named /equivalent/physics_node both take every ~/start: the bag holds
    # two copies of each equivalent run, interleaved 3.3 ms apart, on one wrench topic and one
    # status topic. Split where the stamps go back, that was a run every few messages (the
    # outside test counted 844); it is a flag, and the other model's runs stay whole.
    topic = f'/equivalent/{names.WRENCH_TOPIC}'
    twin = [dock_bags.Message(m.topic, m.log_time + 3_300_000, m.data) for m in messages
            if m.topic in (topic, f'/equivalent/{names.STATUS_TOPIC}')]
    both = sorted(messages + twin, key=lambda m: m.log_time)
    content = read_bag(dock_bags.write_bag(tmp_path / 'bag', both))
    result = measure(content)
    assert content.partial
    [note] = [n for n in content.notes if n.startswith(topic)]
    assert note.startswith(f'{topic}: its header stamps go back to mid-run sim times ')
    assert 'two publishers interleaved on it (two physics nodes of one name?)' in note
    assert 'its runs cannot be told apart and are left out' in note
    rows = {(r.scenario, r.model): r for r in result.runs}
    assert sorted(rows) == [('case1', 'two_body'), ('case2', 'two_body')]
    for scenario, by_model in runs.items():
        row = rows[(scenario, 'two_body')]
        assert row.dissipated_energy_j == pytest.approx(
            by_model['two_body'].dissipated_energy, rel=1e-12)
        assert row.wrench_published == row.wrench_messages


@pytest.mark.unit
def test_runs_one_after_another_are_not_flagged(messages: list[dock_bags.Message],
                                                tmp_path: Path) -> None:
    # Each run starts at sim time 0: the stamps go back there between runs, and only there.
    content = read_bag(dock_bags.write_bag(tmp_path / 'bag', messages))
    measure(content)
    assert not any('mid-run' in n for n in content.notes), content.notes


@pytest.mark.unit
def test_a_model_without_any_status_is_partial_where_others_have_theirs(
        tmp_path: Path, messages: list[dock_bags.Message]) -> None:
    # A physics node killed before the recorder took its dock/status topic leaves wrenches but
    # no status at all; the other model's statuses show that statuses were being recorded.
    lost = '/two_body/' + names.STATUS_TOPIC
    content = read_bag(dock_bags.write_bag(tmp_path / 'bag',
                                           [m for m in messages if m.topic != lost]))
    rows = measure(content).runs
    assert {r.model for r in rows if r.wrench_published is None} == {'two_body'}
    assert content.partial
    assert sum('two_body: no final dock/status' in note for note in content.notes) == 2
    # Without a status on any topic the bag was recorded without them: whole, not partial.
    none = [m for m in messages if not m.topic.endswith('/' + names.STATUS_TOPIC)]
    bare = read_bag(dock_bags.write_bag(tmp_path / 'bare', none))
    measure(bare)
    assert not bare.partial, bare.notes


@pytest.mark.unit
def test_runs_are_labelled_with_the_model_their_status_reports(
        tmp_path: Path, runs: dict[str, dict[str, RunResult]], analysis) -> None:
    # Other namespaces than the demo's: the equivalent model under /two_body (a name that
    # says otherwise) and the two-body model nested deeper. The labels, the metrics of each
    # model and the comparison are those of the demo's layout.
    namespaces = {'equivalent': '/two_body', 'two_body': '/lab/sim_b'}
    bag = dock_bags.write_bag(tmp_path / 'bag', dock_bags.messages(runs, namespaces=namespaces),
                              namespaces=namespaces)
    result = measure(read_bag(bag))
    assert result.content.wrench_topics == {
        'equivalent': '/two_body/' + names.WRENCH_TOPIC,
        'two_body': '/lab/sim_b/' + names.WRENCH_TOPIC}
    reference, _ = analysis
    assert result.runs == reference.runs
    assert result.comparisons == reference.comparisons
    for row in result.runs:
        assert row.dissipated_energy_j == pytest.approx(
            runs[row.scenario][row.model].dissipated_energy, rel=1e-12)
    assert not result.content.partial, result.content.notes


@pytest.mark.unit
def test_two_namespaces_of_one_model_are_told_apart(
        tmp_path: Path, runs: dict[str, dict[str, RunResult]]) -> None:
    # Both nodes report two_body: neither is the reference of the other.
    both = {s: {'equivalent': by_model['two_body'], 'two_body': by_model['two_body']}
            for s, by_model in runs.items()}
    namespaces = {'equivalent': '/a', 'two_body': '/b'}
    relabelled = []
    for m in dock_bags.messages(both, namespaces=namespaces):
        if m.topic == '/a/' + names.STATUS_TOPIC:
            # The statuses of /a say two_body, as its node would.
            msg = dock_bags.TYPESTORE.deserialize_cdr(m.data, names.STATUS_TYPE)
            status = DockStatus.from_message(msg)
            m = dock_bags.Message(m.topic, m.log_time, dock_bags.status_message(
                replace(status, model='two_body'), msg.name))
        relabelled.append(m)
    content = read_bag(dock_bags.write_bag(tmp_path / 'bag', relabelled, namespaces=namespaces))
    result = measure(content)
    assert sorted(content.wrench) == ['two_body@a', 'two_body@b']
    assert result.comparisons == []
    assert '/a, /b: all two_body; their runs are labelled two_body@<namespace>' in content.notes


@pytest.mark.unit
def test_a_namespace_without_statuses_is_labelled_with_its_name(
        tmp_path: Path, runs: dict[str, dict[str, RunResult]]) -> None:
    namespaces = {'equivalent': '/sim_a', 'two_body': '/sim_b'}
    msgs = [m for m in dock_bags.messages(runs, namespaces=namespaces)
            if m.topic != '/sim_b/' + names.STATUS_TOPIC]
    content = read_bag(dock_bags.write_bag(tmp_path / 'bag', msgs, namespaces=namespaces))
    assert list(content.wrench) == ['equivalent', 'sim_b']


@pytest.mark.unit
def test_a_malformed_status_is_left_out_and_named(
        tmp_path: Path, messages: list[dock_bags.Message], analysis) -> None:
    # An approach status without its run number (damage, or another publisher on the topic):
    # the others still place the runs, and the note names the key.
    topic = '/equivalent/' + names.STATUS_TOPIC
    kv, status = dock_bags.T['diagnostic_msgs/msg/KeyValue'], dock_bags.T[
        'diagnostic_msgs/msg/DiagnosticStatus']
    damaged = []
    for m in messages:
        if m.topic == topic:
            msg = dock_bags.TYPESTORE.deserialize_cdr(m.data, names.STATUS_TYPE)
            if msg.message == names.PHASE_APPROACH:
                msg = status(level=msg.level, name=msg.name, message=msg.message,
                             hardware_id='', values=[kv(key=v.key, value=v.value)
                                                     for v in msg.values if v.key != 'run'])
                m = dock_bags.Message(m.topic, m.log_time, dock_bags._cdr(msg, names.STATUS_TYPE))
        damaged.append(m)
    content = read_bag(dock_bags.write_bag(tmp_path / 'bag', damaged))
    result = measure(content)
    reference, _ = analysis
    assert result.runs == reference.runs
    assert content.partial
    assert (f"{topic}: 2 message(s) that are not dock statuses (first: dock/status run: "
            f"missing; the status has 'phase', 'sim_time_s', 'peak_force_n', "
            f"'dissipated_energy_j', 'expected_dissipated_energy_j', 'model', 'reason'), left "
            f"out; the results are partial") in content.notes


@pytest.mark.unit
def test_outputs(analysis) -> None:
    result, out = analysis
    written = sorted(p.name for p in out.iterdir())
    assert written == sorted(['comparison.csv', 'fig_00_case1.png', 'fig_01_case2.png',
                              'report.md', 'summary.csv', 'summary.json', 'summary.md',
                              'topics.csv', 'wrench_comparison.csv'])
    assert sorted(p.name for p in result.files) == written
    with open(out / 'summary.csv', newline='') as handle:
        reader = csv.DictReader(handle)
        assert reader.fieldnames == [f.name for f in fields(RunMetrics)]
        table = list(reader)
    assert [(r['scenario'], r['model']) for r in table] == [
        ('case1', 'equivalent'), ('case1', 'two_body'), ('case2', 'equivalent'),
        ('case2', 'two_body')]
    assert float(table[0]['peak_force_n']) == result.runs[0].peak_force_n
    with open(out / 'comparison.csv', newline='') as handle:
        reader = csv.DictReader(handle)
        assert reader.fieldnames == [f.name for f in fields(Comparison)]
        assert len(list(reader)) == 2
    with open(out / 'topics.csv', newline='') as handle:
        counts = {r['topic']: int(r['messages']) for r in csv.DictReader(handle)}
    assert counts['/equivalent/dock/wrench'] == counts['/two_body/dock/wrench'] == 4000
    assert counts['/dock/scenario'] == 4
    doc = json.loads((out / 'summary.json').read_text())
    assert doc['paper']['peak_force_n'] == PAPER_PEAK_FORCE_N
    assert [r['peak_force_n'] for r in doc['runs']] == [r.peak_force_n for r in result.runs]
    assert doc['figures'] == {'case1': 'fig_00_case1.png', 'case2': 'fig_01_case2.png'}
    report = (out / 'report.md').read_text()
    assert '37500' in report and '3.75e+04' in report
    assert f'{max(r.peak_force_n for r in result.runs):.4g} N' in report
    assert '](fig_00_case1.png)' in report and 'NRMSE' in report
    # Each run's row gives the bag's sampled peak, then the node's inner-step peak.
    assert '| peak \\|F\\| (N) | inner-step peak \\|F\\| (N) |' in report
    for row in result.runs:
        assert (f'| {row.model} | {row.peak_force_n:.6g} | {row.status_peak_force_n:.6g} |'
                in report)
    summary = (out / 'summary.md').read_text()
    assert summary.count('| case1 |') == 3  # two run rows and one comparison row


@pytest.mark.unit
def test_six_component_comparison_matches_the_core_series(
        analysis, runs: dict[str, dict[str, RunResult]]) -> None:
    # The bag carries every step's wrench, so the analysis must find what the same comparison
    # finds on the core's own series; the CSV and JSON hold the same numbers.
    result, out = analysis
    assert [(c.scenario, c.model, c.reference) for c in result.components] == [
        ('case1', 'equivalent', 'two_body'), ('case2', 'equivalent', 'two_body')]
    for row in result.components:
        two, eq = runs[row.scenario]['two_body'].series, runs[row.scenario]['equivalent'].series
        assert two is not None and eq is not None
        core = compare_wrenches(two.time, np.hstack((two.force, two.torque)),
                                np.hstack((eq.force, eq.torque)))
        for name in COMPONENTS:
            for field in (f'nrmse_{name}', f'peak_{name}', f'reference_peak_{name}'):
                mine, theirs = getattr(row.comparison, field), getattr(core, field)
                assert mine == pytest.approx(theirs, rel=1e-9, nan_ok=True), field
        assert row.comparison.axial_time_shift_s == pytest.approx(core.axial_time_shift_s,
                                                                  abs=1e-9)
    with open(out / 'wrench_comparison.csv', newline='') as handle:
        table = list(csv.DictReader(handle))
    assert [r['scenario'] for r in table] == ['case1', 'case2']
    assert float(table[1]['nrmse_torque_y']) == result.components[1].comparison.nrmse_torque_y
    doc = json.loads((out / 'summary.json').read_text())
    assert doc['wrench_comparisons'][1]['worst_component'] == (
        result.components[1].comparison.worst_component)
    report = (out / 'report.md').read_text()
    assert 'in all six components' in report and '| torque_y |' in report


@pytest.mark.unit
def test_figures_are_pngs(analysis) -> None:
    import matplotlib.image

    _, out = analysis
    for name in ('fig_00_case1.png', 'fig_01_case2.png'):
        path = out / name
        assert path.stat().st_size > 10_000
        image = matplotlib.image.imread(path)
        assert image.ndim == 3 and image.shape[0] > 300 and image.shape[1] > 500
        assert image.std() > 0.05  # not a blank canvas


@pytest.mark.unit
def test_analyze_writes_only_into_out(bags: dict[tuple[str, int], Path], tmp_path: Path,
                                      monkeypatch: pytest.MonkeyPatch) -> None:
    bag = tmp_path / 'bag'
    shutil.copytree(bags[('sqlite3', 3)], bag)
    before = {p: p.stat().st_mtime_ns for p in bag.iterdir()}
    work = tmp_path / 'cwd'
    work.mkdir()
    monkeypatch.chdir(work)
    analyze(bag, tmp_path / 'out', plots=False)
    assert {p: p.stat().st_mtime_ns for p in bag.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ['bag', 'cwd', 'out']
    assert not list(work.iterdir())


@pytest.mark.unit
def test_bag_without_metadata_is_read_from_its_files(bags: dict[tuple[str, int], Path],
                                                     tmp_path: Path) -> None:
    # A recorder killed before close leaves its closed splits but maybe no metadata.yaml.
    bag = tmp_path / 'unclosed'
    shutil.copytree(bags[('mcap', 2)], bag)
    (bag / 'metadata.yaml').unlink()
    content = read_bag(bag)
    assert not content.complete and any('metadata.yaml' in n for n in content.notes)
    assert measure(content).runs == measure(read_bag(bags[('mcap', 2)])).runs


def _empty_bag(path: Path) -> Path:
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP):
        pass
    return path


def _chatter_bag(path: Path) -> Path:
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection('/chatter', names.SCENARIO_TYPE,
                                     typestore=dock_bags.TYPESTORE)
        writer.write(conn, 1, dock_bags._string('hello'))
    return path


def _truncated(path: Path, source: Path) -> Path:
    shutil.copytree(source, path)
    storage = next(p for p in path.iterdir() if p.suffix == '.mcap')
    data = storage.read_bytes()
    storage.write_bytes(data[:len(data) // 2])
    return path


def _dock_topics_no_messages(path: Path) -> Path:
    with Writer(path, version=9, storage_plugin=StoragePlugin.SQLITE3) as writer:
        writer.add_connection('/two_body/dock/wrench', names.WRENCH_TYPE,
                              typestore=dock_bags.TYPESTORE)
    return path


def _not_a_bag(path: Path) -> Path:
    path.mkdir()
    (path / 'notes.txt').write_text('not a bag')
    return path


def _bad_metadata(path: Path, source: Path) -> Path:
    shutil.copytree(source, path)
    (path / 'metadata.yaml').write_text('rosbag2_bagfile_information: {version: 9}\n')
    return path


@pytest.mark.unit
@pytest.mark.parametrize('make,message', [
    (lambda p, b: p / 'missing', 'does not exist'),
    (lambda p, b: _not_a_bag(p / 'dir'), 'not a rosbag2 bag'),
    (lambda p, b: (p / 'file.txt', (p / 'file.txt').write_text('x'))[0], 'not a rosbag2 bag'),
    (lambda p, b: _truncated(p / 'cut', b[('mcap', 1)]), 'truncated or corrupt'),
    (lambda p, b: _bad_metadata(p / 'meta', b[('mcap', 1)]), 'metadata key is missing'),
    (lambda p, b: _empty_bag(p / 'empty'), 'empty'),
    (lambda p, b: _chatter_bag(p / 'chatter'), 'no dock wrench topic'),
    (lambda p, b: _dock_topics_no_messages(p / 'quiet'), 'hold no messages'),
], ids=['missing', 'not-a-bag-dir', 'plain-file', 'truncated', 'bad-metadata', 'empty',
        'no-dock-topics', 'no-wrench-messages'])
def test_bad_input_is_one_bag_error(tmp_path: Path, bags: dict[tuple[str, int], Path],
                                    make, message: str, capsys: pytest.CaptureFixture[str]
                                    ) -> None:
    path = make(tmp_path, bags)
    with pytest.raises(BagError, match=message) as caught:
        read_bag(path)
    assert str(path) in str(caught.value) and '\n' not in str(caught.value)
    code = cli.main(['analyze', str(path), '--out', str(tmp_path / 'out')])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith('dock-sim analyze: error: ') and err.count('\n') == 1
    assert not (tmp_path / 'out').exists()


@pytest.mark.unit
def test_cli_analyze_prints_a_summary(bags: dict[tuple[str, int], Path], tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(['analyze', str(bags[('sqlite3', 3)]), '--out', str(tmp_path / 'o'),
                     '--no-plots']) == 0
    out = capsys.readouterr().out
    assert 'case1 equivalent vs two_body: NRMSE axial' in out
    assert (tmp_path / 'o' / 'report.md').is_file()
    assert not list((tmp_path / 'o').glob('*.png'))


@pytest.mark.unit
def test_cli_analyze_defaults_out_to_the_cwd(bags: dict[tuple[str, int], Path],
                                             tmp_path: Path,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert cli.main(['analyze', str(bags[('mcap', 2)]), '--no-plots']) == 0
    assert (tmp_path / 'mcap_2_analysis' / 'report.md').is_file()


@pytest.mark.slow
def test_analysis_imports_neither_rclpy_nor_the_physics() -> None:
    code = ('import sys, dock_sim.analysis, dock_sim.analysis.plots, dock_sim.analysis.report, '
            'dock_sim.bench.analysis, dock_sim.verbs.analyze\n'
            'bad = [m for m in ("rclpy", "pybullet", "dock_sim.core.simulation", '
            '"dock_sim.core.platform") if m in sys.modules]\n'
            'print(bad)')
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=60, check=True)
    assert done.stdout.strip() == '[]'


def _bag_with_hostile_names(path: Path) -> Path:
    """Topic namespaces and scenario names that look like paths out of --out."""
    runs = dock_bags.core_runs(0.05)
    hostile = {'/equivalent/': '/../../../escape_ns/', '/two_body/': f'/{path.parent}/abs_ns/'}
    msgs = []
    for m in dock_bags.messages(runs):
        topic = m.topic
        for old, new in hostile.items():
            topic = topic.replace(old, new)
        data = m.data
        if m.topic == '/' + names.SCENARIO_TOPIC:
            marker = ScenarioMarker.decode(dock_bags.TYPESTORE.deserialize_cdr(
                data, names.SCENARIO_TYPE).data)
            scenario = {'case1': '../../../escape_scenario', 'case2': 'x/' * 200 + 'long'}[
                marker.scenario]
            data = dock_bags._string(dataclasses.replace(marker, scenario=scenario).encode())
        msgs.append(dock_bags.Message(topic, m.log_time, data))
    topics = {}
    for old, (msgtype, qos) in dock_bags.TOPICS.items():
        new = old
        for a, b in hostile.items():
            new = new.replace(a, b)
        topics[new] = (msgtype, qos)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {t: writer.add_connection(t, msgtype, typestore=dock_bags.TYPESTORE,
                                          offered_qos_profiles=[dock_bags.rosbags_qos(q)])
                 for t, (msgtype, q) in topics.items()}
        for m in msgs:
            writer.write(conns[m.topic], m.log_time, m.data)
    return path


@pytest.mark.slow
def test_analysis_writes_only_under_out(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    work = tmp_path / 'a' / 'b' / 'c'
    work.mkdir(parents=True)
    bag = _bag_with_hostile_names(work / 'bag')
    monkeypatch.chdir(work)
    before = set(tmp_path.rglob('*'))
    out = work / 'out'
    code = cli.main(['analyze', str(bag), '--out', str(out)])
    assert code == 0, capsys.readouterr().err
    new = set(tmp_path.rglob('*')) - before
    assert new and all(out in p.parents or p == out for p in new), sorted(new)
    figures = sorted(p.name for p in out.glob('*.png'))
    assert len(figures) == 2 and all(len(name) < 120 for name in figures), figures
    assert not list(tmp_path.rglob('escape*')) and not (tmp_path / 'abs_ns').exists()
def _later(m: dock_bags.Message, offset_ns: int) -> dock_bags.Message:
    """The message with its carried sim time (wrench header, /clock) `offset_ns` later."""
    store = dock_bags.TYPESTORE
    if m.topic.endswith('/' + names.WRENCH_TOPIC) or m.topic == names.CLOCK_TOPIC:
        msgtype = names.WRENCH_TYPE if m.topic != names.CLOCK_TOPIC else names.CLOCK_TYPE
        msg = store.deserialize_cdr(m.data, msgtype)
        stamp = msg.header.stamp if msgtype == names.WRENCH_TYPE else msg.clock
        total = stamp.sec * 1_000_000_000 + stamp.nanosec + offset_ns
        stamp.sec, stamp.nanosec = divmod(total, 1_000_000_000)
        return dock_bags.Message(m.topic, m.log_time, bytes(store.serialize_cdr(msg, msgtype)))
    return m


@pytest.mark.unit
def test_runs_on_a_monotonic_sim_clock_measure_as_runs_from_zero(
        tmp_path: Path, messages: list[dock_bags.Message], analysis) -> None:
    """simtime.py: the second run starts after the first's end plus a gap, not at 0 again;
    the analysis cuts there and counts each run's times from its start: the same numbers."""
    from dock_interfaces_py.simtime import next_run_start_ns
    second = next_run_start_ns(0, DURATION)
    assert second == 3_000_000_000  # 2 s of run, 1 s of gap: already a whole second
    starts = [m.log_time for m in messages if m.topic == '/' + names.SCENARIO_TOPIC
              and b'"start"' in m.data]
    moved = [_later(m, second) if m.log_time >= starts[1] else m for m in messages]
    content = read_bag(dock_bags.write_bag(tmp_path / 'bag', moved))
    result, _ = analysis
    again = measure(content)
    assert [(s.name, {m: r.start_ns for m, r in s.runs.items()}) for s in again.scenarios] == [
        ('case1', {'equivalent': 0, 'two_body': 0}),
        ('case2', {'equivalent': second, 'two_body': second})]
    assert again.runs == result.runs
    assert again.comparisons == result.comparisons
