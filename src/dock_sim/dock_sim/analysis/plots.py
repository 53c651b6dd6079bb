"""Fig 9/10-style plots: both models' axial docking force against sim time, and the difference."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use('Agg')  # files only, never a window

import matplotlib.pyplot as plt  # noqa: E402

from dock_sim.analysis.content import Scenario  # noqa: E402
from dock_sim.analysis.metrics import REFERENCE_MODEL, aligned  # noqa: E402

LABELS = {
    'two_body': 'two-body (spacecraft collision) model',
    'equivalent': 'equivalent-mass model',
}
COLOURS = {'two_body': 'tab:blue', 'equivalent': 'tab:orange'}


def scenario_title(scenario: Scenario) -> str:
    params = scenario.parameters
    bits = []
    if 'relative_velocity' in params:
        bits.append(f'v = {float(params["relative_velocity"]) * 1000:.0f} mm/s')  # type: ignore
    if 'pitch_deg' in params:
        bits.append(f'pitch = {float(params["pitch_deg"]):g}°')  # type: ignore[arg-type]
    return scenario.name + (f' ({", ".join(bits)})' if bits else '')


def plot_scenario(scenario: Scenario, path: Path) -> Path:
    """Write one PNG for a scenario and return its path."""
    runs = scenario.runs
    compared = [m for m in runs if m != REFERENCE_MODEL]
    has_diff = REFERENCE_MODEL in runs and bool(compared)
    fig, axes = plt.subplots(2 if has_diff else 1, 1, sharex=True, figsize=(8.0, 6.0 if has_diff
                             else 4.0), squeeze=False,
                             gridspec_kw={'height_ratios': [3, 2] if has_diff else [1]})
    top = axes[0, 0]
    order = sorted(runs, key=lambda m: (m != REFERENCE_MODEL, m))
    for model in order:
        w = runs[model].wrench
        top.plot(w.time, w.force[:, 0], label=LABELS.get(model, model),
                 color=COLOURS.get(model), linewidth=1.6 if model == REFERENCE_MODEL else 1.0,
                 linestyle='-' if model == REFERENCE_MODEL else '--')
    top.set_ylabel('axial docking force $F_x$ (N)')
    top.set_title(f'Docking force, {scenario_title(scenario)}')
    top.grid(True, alpha=0.3)
    top.legend(loc='upper right', fontsize='small')
    if has_diff:
        bottom = axes[1, 0]
        for model in compared:
            t, ref, other = aligned(runs[REFERENCE_MODEL].wrench, runs[model].wrench)
            bottom.plot(t, other[:, 0] - ref[:, 0], color=COLOURS.get(model, 'tab:red'),
                        linewidth=1.0, label=f'{LABELS.get(model, model)} − two-body')
        bottom.axhline(0.0, color='black', linewidth=0.5)
        bottom.set_ylabel('difference $\\Delta F_x$ (N)')
        bottom.grid(True, alpha=0.3)
        bottom.legend(loc='upper right', fontsize='small')
    axes[-1, 0].set_xlabel('sim time (s)')
    if not any(len(r.wrench) for r in runs.values()):
        top.text(0.5, 0.5, 'no samples', transform=top.transAxes, ha='center')
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f'.{path.name}.tmp')
    fig.savefig(tmp, dpi=120, format='png')
    plt.close(fig)
    tmp.replace(path)
    return path

