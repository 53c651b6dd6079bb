"""bench/mutate.py's sample: a fixed draw by name, and the kill rate's lower bound."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

pytestmark = pytest.mark.unit

_SPEC = importlib.util.spec_from_file_location(
    'bench_mutate', Path(__file__).resolve().parents[1] / 'bench' / 'mutate.py')
assert _SPEC is not None and _SPEC.loader is not None
mutate = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(mutate)

NAMES = [f'dock_sim.core.contact.x_f{i % 37}__mutmut_{i}' for i in range(20000)]


def test_the_sample_is_a_fixed_draw_of_about_its_fraction_and_nests() -> None:
    small = {n for n in NAMES if mutate.in_sample(n, 0.04)}
    large = {n for n in NAMES if mutate.in_sample(n, 0.08)}
    # A binomial count of 20,000 draws at 4 %: mean 800, standard deviation 27.7.
    assert abs(len(small) - 800) < 5 * 27.7
    assert abs(len(large) - 1600) < 5 * 38.4
    assert small < large    # a larger sample keeps every mutant of the smaller one
    assert small == {n for n in NAMES if mutate.in_sample(n, 0.04)}
    assert all(mutate.in_sample(n, 1.0) for n in NAMES[:100])


def test_sampled_keeps_each_file_and_only_its_drawn_mutants() -> None:
    by_file = {'a.py': {n: 'killed' for n in NAMES[:500]}, 'b.py': {}}
    out = mutate.sampled(by_file, 0.1)
    assert set(out) == {'a.py', 'b.py'} and out['b.py'] == {}
    assert set(out['a.py']) == {n for n in NAMES[:500] if mutate.in_sample(n, 0.1)}


@pytest.mark.parametrize('killed, n, lower', [
    (95, 100, 0.88825),       # the Wilson interval of 95/100 at 95 %: [0.8883, 0.9785]
    (50, 100, 0.40383),       # 50/100: [0.4038, 0.5962]
    (200, 200, 200 / (200 + 1.96 ** 2)),   # none survived: n / (n + z^2)
])
def test_wilson_lower_bound_by_value(killed: int, n: int, lower: float) -> None:
    assert mutate.wilson_lower_bound(killed, n) == pytest.approx(lower, abs=5e-5)


def test_the_sample_note_counts_too_slow_as_killed_and_leaves_out_the_unrun() -> None:
    # mutmut's own timeouts are a CPU limit a fixture can reach: not a verdict, run again.
    by_file = {'a.py': {'m1': 'killed', 'm2': 'too slow', 'm3': 'survived', 'm4': 'not checked',
                        'm5': 'timeout'}}
    note = mutate.sample_note(by_file, 0.04)
    assert '3 mutants run, 2 killed (or too slow) (66.7 %' in note
    assert f'lower bound {100 * mutate.wilson_lower_bound(2, 3):.1f} %' in note


def test_a_sample_stopped_early_is_the_sample_of_its_first_unrun_draw() -> None:
    names = sorted(NAMES[:400], key=mutate.draw)
    ran = {n: 'killed' for n in names[:150]}
    by_file = {'a.py': {**ran, **{n: 'not checked' for n in names[150:]}}}
    complete = mutate.complete_fraction(by_file)
    assert complete == mutate.draw(names[150])
    assert set(mutate.sampled(by_file, complete)['a.py']) == set(names[:150])
    assert mutate.complete_fraction({'a.py': ran}) == 1.0
