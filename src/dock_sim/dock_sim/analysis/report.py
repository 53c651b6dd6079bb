"""Summary tables (Markdown, CSV, JSON) and report.md, written into one output directory."""

from __future__ import annotations

import csv
import io
import json
import math
import re
from collections.abc import Sequence
from dataclasses import asdict, fields
from pathlib import Path

from dock_sim.analysis.content import BagContent, Scenario
from dock_sim.fileio import write_atomic
from dock_sim.analysis.metrics import (PAPER_PEAK_FORCE_N, REFERENCE_MODEL,
                                       Comparison, ComponentRow, RunMetrics)
from dock_sim.equivalence import COMPONENTS, WrenchComparison

# TABLE I: six buffer legs, each 1.5e4 N/m and 2000 N s/m.
PAPER_LEGS = 6
PAPER_LEG_STIFFNESS = 1.5e4
PAPER_LEG_DAMPING = 2000.0
TOPIC_FIELDS = ('topic', 'type', 'messages')
REPORT_FILE = 'report.md'
COMPONENTS_CSV = 'wrench_comparison.csv'
# Every file the analysis writes whatever the bag holds (figures depend on its scenarios).
FIXED_FILES = ('summary.csv', 'comparison.csv', COMPONENTS_CSV, 'topics.csv', 'summary.json',
               'summary.md', REPORT_FILE)


def file_stem(name: str) -> str:
    """A scenario name as a safe file-name part: no separators, and short (file names end at
    255 bytes; the figure index keeps cut names apart)."""
    return re.sub(r'[^A-Za-z0-9_.-]+', '_', name).strip('_')[:80].strip('_') or 'scenario'


def figure_name(scenario: Scenario) -> str:
    return f'fig_{scenario.index:02d}_{file_stem(scenario.name)}.png'


def legs_figure_name(scenario: Scenario) -> str:
    return f'legs_{scenario.index:02d}_{file_stem(scenario.name)}.png'


def animation_names(scenario: Scenario) -> tuple[str, str]:
    """The scenario's GIF and key-frame strip."""
    stem = f'{scenario.index:02d}_{file_stem(scenario.name)}'
    return f'anim_{stem}.gif', f'keys_{stem}.png'


def _plain(value: object) -> object:
    """JSON-safe: NaN and infinities become null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _cell(value: object, digits: int = 6) -> str:
    if value is None:
        return ''
    if isinstance(value, bool):
        return 'yes' if value else 'no'
    if isinstance(value, float):
        return '' if not math.isfinite(value) else f'{value:.{digits}g}'
    return str(value)


def _csv(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator='\n')
    writer.writerow(header)
    for row in rows:
        writer.writerow(['' if v is None else repr(v) if isinstance(v, float) else v
                         for v in row])
    return buffer.getvalue()


def _markdown(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    def cell(text: str) -> str:
        return text.replace('|', '\\|')

    lines = ['| ' + ' | '.join(map(cell, header)) + ' |', '|' + '---|' * len(header)]
    lines += ['| ' + ' | '.join(cell(_cell(v)) for v in row) + ' |' for row in rows]
    return '\n'.join(lines) + '\n'


def topic_rows(content: BagContent) -> list[tuple[str, str, int]]:
    return [(t.name, t.msgtype, t.messages) for t in sorted(content.topics.values())]


COMPONENT_FIELDS = ('scenario', 'model', 'reference',
                    *(f.name for f in fields(WrenchComparison)))


def summary_document(content: BagContent, rows: list[RunMetrics],
                     comparisons: list[Comparison], figures: dict[str, str],
                     components: Sequence[ComponentRow] = ()) -> dict[str, object]:
    return _plain({
        'bag': str(content.path),
        'storage': content.storage,
        'files': [f.name for f in content.files],
        'complete': content.complete,
        'partial': content.partial,
        'topics': [dict(zip(TOPIC_FIELDS, r)) for r in topic_rows(content)],
        'runs': [asdict(r) for r in rows],
        'comparisons': [asdict(c) for c in comparisons],
        'wrench_comparisons': [c.as_dict() for c in components],
        'figures': figures,
        'reference_model': REFERENCE_MODEL,
        'paper': {'peak_force_n': PAPER_PEAK_FORCE_N},
        'notes': content.notes,
    })  # type: ignore[return-value]


def _values(obj: object) -> list[object]:
    return [getattr(obj, f.name) for f in fields(obj)]  # type: ignore[arg-type]


def write_tables(out: Path, content: BagContent, rows: list[RunMetrics],
                 comparisons: list[Comparison], figures: dict[str, str],
                 components: Sequence[ComponentRow] = ()) -> list[Path]:
    run_fields = [f.name for f in fields(RunMetrics)]
    cmp_fields = [f.name for f in fields(Comparison)]
    topics = topic_rows(content)
    files = {
        'summary.csv': _csv(run_fields, [_values(r) for r in rows]),
        'comparison.csv': _csv(cmp_fields, [_values(c) for c in comparisons]),
        'topics.csv': _csv(TOPIC_FIELDS, topics),
        COMPONENTS_CSV: _csv(COMPONENT_FIELDS,
                             [list(c.as_dict().values()) for c in components]),
        'summary.json': json.dumps(summary_document(content, rows, comparisons, figures,
                                                    components), indent=2) + '\n',
        'summary.md': (f'# Summary of {content.path.name}\n\n## Runs\n\n'
                       + _markdown(run_fields, [_values(r) for r in rows])
                       + '\n## Model comparison\n\n'
                       + _markdown(cmp_fields, [_values(c) for c in comparisons])
                       + '\n## Topics\n\n' + _markdown(TOPIC_FIELDS, topics)),
    }
    written = []
    for name, text in files.items():
        write_atomic(out / name, text)
        written.append(out / name)
    return written


def equivalent_mass(scenario: Scenario, rows: list[RunMetrics]) -> float | None:
    """μ from eq (7), A = ½ μ v²: A as the physics node reports it, v from the marker."""
    v = scenario.parameters.get('relative_velocity')
    energies = [r.expected_dissipated_energy_j for r in rows
                if r.scenario == scenario.name and r.expected_dissipated_energy_j]
    if not isinstance(v, (int, float)) or not v or not energies:
        return None
    return 2.0 * float(energies[0]) / float(v) ** 2


def peak_note(scenarios: list[Scenario], rows: list[RunMetrics]) -> str:
    """Why our peak differs from the paper's 3.75e4 N (docs/physics.md §3)."""
    ours = max((r.peak_force_n for r in rows), default=0.0)
    text = (f'Our largest docking force is {ours:.4g} N; the paper reports a maximum amplitude '
            f'of {PAPER_PEAK_FORCE_N:.4g} N (§III.C, Fig 9-10), {PAPER_PEAK_FORCE_N / ours:.3g} '
            f'times ours. ' if ours > 0 else 'The bag holds no non-zero docking force. ')
    text += ('The paper gives TABLE I (legs) and TABLE II (initial conditions) only: not the '
             'masses, the ring diameter, the leg geometry, the ring contact stiffness or the run '
             'length, so its peak cannot be reproduced from what it publishes. ')
    for scenario in scenarios:
        mu = equivalent_mass(scenario, rows)
        v = scenario.parameters.get('relative_velocity')
        if mu is None or not isinstance(v, (int, float)):
            continue
        k = PAPER_LEGS * PAPER_LEG_STIFFNESS
        bound = float(v) * math.sqrt(k * mu)
        needed = (PAPER_PEAK_FORCE_N / float(v)) ** 2 / k
        text += (f'With this bag\'s equivalent mass μ = {mu:.4g} kg (from eq (6)-(7) and the '
                 f'reported energy) at {float(v):g} m/s, six TABLE I legs ({k:.3g} N/m together) '
                 f'can carry at most v0·√(kμ) = {bound:.4g} N (or c·v0 = '
                 f'{PAPER_LEGS * PAPER_LEG_DAMPING * float(v):.4g} N when heavily damped); '
                 f'{PAPER_PEAK_FORCE_N:.4g} N from the legs alone would need μ ≈ {needed:.2g} '
                 f'kg. The paper\'s peak most likely comes from the ring-ring contact '
                 f'stiffness, which it does not state; ours is a modelling choice '
                 f'(config/platform.yaml). ')
        break
    text += ('What the paper does claim, and this report checks, is that both models show the '
             'same peaks and valleys and decay to zero: see the NRMSE column.')
    return text


def component_lines(c: ComponentRow) -> list[str]:
    """The six-component comparison of one model in a scenario, as a Markdown table."""
    w = c.comparison
    header = ['component', 'NRMSE (own two-body peak)', 'NRMSE (vector peak)',
              f'peak {c.model}', f'peak {c.reference}', 'peak ratio']
    body = [(name, _cell_pct(getattr(w, f'nrmse_{name}')),
             _cell_pct(getattr(w, f'nrmse_{name}_of_vector_peak')), getattr(w, f'peak_{name}'),
             getattr(w, f'reference_peak_{name}'), getattr(w, f'peak_ratio_{name}'))
            for name in COMPONENTS]
    periods = (f'; pitch rocking period {w.rocking_period_s:.3g} s against '
               f'{w.reference_rocking_period_s:.3g} s' if w.rocking_period_s is not None
               and w.reference_rocking_period_s is not None else '')
    return [f'{c.model} against {c.reference} in all six components (forces N, torques N m; '
            f'[{COMPONENTS_CSV}]({COMPONENTS_CSV})): NRMSE of the force vector '
            f'{_cell_pct(w.nrmse_force_vector)}, of the torque vector '
            f'{_cell_pct(w.nrmse_torque_vector)}; the axial histories align best '
            f'shifted by {w.axial_time_shift_s * 1000:+.0f} ms (axial NRMSE then '
            f'{_cell_pct(w.nrmse_force_x_aligned)}){periods}.', '', _markdown(header, body)]


def _cell_pct(value: float) -> str:
    return f'{value:.2%}' if math.isfinite(value) else ''


def write_report(out: Path, content: BagContent, scenarios: list[Scenario],
                 rows: list[RunMetrics], comparisons: list[Comparison],
                 figures: dict[str, str], components: Sequence[ComponentRow] = (),
                 animations: dict[str, tuple[str, str]] | None = None,
                 leg_figures: dict[str, str] | None = None) -> Path:
    """report.md: what was read, the per-scenario numbers and figures, and the paper beside.

    `animations` maps a scenario to its GIF and key-frame strip (analysis/scene.py).
    """
    animations = animations or {}
    leg_figures = leg_figures or {}
    lines = [f'# Docking analysis of `{content.path.name}`', '',
             f'Bag `{content.path}` ({content.storage}, {len(content.files)} file(s): '
             f'{", ".join(f.name for f in content.files)}). Tables: [summary.md](summary.md), '
             f'[summary.csv](summary.csv), [comparison.csv](comparison.csv), '
             f'[topics.csv](topics.csv), [{COMPONENTS_CSV}]({COMPONENTS_CSV}), '
             f'[summary.json](summary.json).', '',
             'Forces are the docking wrench on the target ring in `target_port` axes (x along '
             'the docking axis), N; times are sim time from each run\'s start, s. The settle '
             'time is the physics node\'s: from it on the docking force and moment stay under '
             'their settle fraction of their peaks for the hold time, with the residual motion '
             'energy under its fraction of eq (6) (the `settle.*` parameters); residual is that '
             'energy at the end of the run, as a fraction of eq (6). NRMSE is the rms '
             'difference from the two-body model normalised by the two-body peak |F|. '
             'Peak |F| is the largest published sample (one per publish period); the '
             'inner-step peak is the physics node\'s own, tracked at every inner step with '
             'the parabola through the top three, so it is the larger when the top falls '
             'between published samples (TABLE II case 1: about 1.4 %).', '']
    if content.partial:
        lines += ['**Partial result**: the bag holds less than its runs published, or could not '
                  'be read whole; see the notes at the end.', '']
    paper = PAPER_PEAK_FORCE_N
    for scenario in scenarios:
        mine = [r for r in rows if r.scenario == scenario.name]
        lines += [f'## {scenario.name}', '']
        if scenario.parameters:
            lines += ['Set by the scenario node: ' + ', '.join(
                f'`{k}` = {v}' for k, v in sorted(scenario.parameters.items())) + '.', '']
        if scenario.outcome:
            lines += [f'Outcome reported by the scenario node: {scenario.outcome}.', '']
        header = ['model', 'peak |F| (N)', 'inner-step peak |F| (N)', 'paper peak (N)',
                  'peak time (s)', 'settle time (s)', 'residual', 'captured', 'final phase',
                  'dissipated (J)', 'eq (6) expected (J)', 'wrench messages']
        lines.append(_markdown(header, [
            (r.model, r.peak_force_n, r.status_peak_force_n, paper, r.peak_force_time_s,
             r.settle_time_s, r.residual_energy_fraction, r.captured, r.final_phase,
             r.dissipated_energy_j, r.expected_dissipated_energy_j, r.wrench_messages)
            for r in mine]))
        for c in comparisons:
            if c.scenario == scenario.name:
                lines += [f'{c.model} against {c.reference}: NRMSE of the axial force '
                          f'{c.nrmse_axial:.3%}, of the force vector {c.nrmse_magnitude:.3%} '
                          f'over {c.samples_compared} samples; peak differs by '
                          f'{c.peak_difference_pct:+.2f} % and '
                          f'{c.peak_time_difference_s * 1000:+.1f} ms.', '']
        for row in components:
            if row.scenario == scenario.name:
                lines += component_lines(row)
        if scenario.name in figures:
            lines += [f'![{scenario.name}]({figures[scenario.name]})', '']
        if scenario.name in leg_figures:
            lines += ['The six buffer legs of each model (dock/legs, 30 Hz of sim time): force, '
                      'compressive positive, and stroke; the dashed line is the capture:', '',
                      f'![{scenario.name} legs]({leg_figures[scenario.name]})', '']
        if scenario.name in animations:
            gif, strip = animations[scenario.name]
            lines += ['Both models docking, seen from +z (two_body shifted along y by its '
                      'display_offset), from the recorded dock/markers; legs coloured by load '
                      '(red: compression), the arrow is the docking force:', '',
                      f'![{scenario.name} animation]({gif})', '',
                      f'![{scenario.name} key frames]({strip})', '']
    lines += ['## Against the paper', '', peak_note(scenarios, rows), '',
              '## Topics', '', _markdown(TOPIC_FIELDS, topic_rows(content))]
    if content.notes:
        lines += ['## Notes', ''] + [f'- {n}' for n in content.notes] + ['']
    path = out / REPORT_FILE
    write_atomic(path, '\n'.join(lines))
    return path

