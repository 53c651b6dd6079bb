"""The README's parameter table is the one the specs generate."""

from __future__ import annotations

from pathlib import Path

from dock_interfaces_py import params as specs
from dock_interfaces_py.docs import BEGIN, END, parameters_markdown

README = Path(__file__).resolve().parents[1] / 'README.md'


def test_readme_parameter_table_is_generated_from_the_specs() -> None:
    text = README.read_text()
    start, stop = text.index(BEGIN), text.index(END) + len(END)
    assert text[start:stop] == parameters_markdown(), (
        'README parameter table is stale: regenerate it with `dock-sim params`')
    for spec in specs.PHYSICS_NODE_PARAMS:
        assert f'| `{spec.name}` |' in text
