"""Mutation testing of the core and the metrics with mutmut: `./dev mutate` (slow; not in CI).

    ./dev mutate                  # run every mutant not yet run, then print the summary
    ./dev mutate --fresh          # forget earlier results first
    ./dev mutate --summary        # only print the summary of the results so far
    ./dev mutate --jobs 2         # mutants in parallel (default 1: the machine is shared)
    ./dev mutate -- 'dock_sim.core.models*'   # only these mutants (mutmut's name patterns)
    ./dev mutate --sample 0.04    # a reproducible 4 % random sample of every file's mutants

A whole run costs about 40 h on 2 cores: a mutant that survives runs every test that reaches
its function, and the core's functions are reached by most of the selection (about 18 min of
tests under mutmut). `--sample F` runs, and summarises, only the mutants whose name hashes
below F (SHA-256 of the name, first 8 bytes, over 2^64): the same mutants on every tree that
has them, drawn alike from every file, so the sample's kill rate estimates the whole one.

A sample is run by this script, not by `mutmut run`. mutmut orders a mutant's tests by their
measured call time, which leaves out module fixtures: test_golden's tests measure 0 s but
its fixture runs two 15 s TABLE II runs, so every core mutant ran them first, and a mutant
that a config test kills in a second could time out on mutmut's CPU limit before it got
there (timeouts, counted as killed, that nothing had checked). The script first runs
scenarios.py's 53 mutants with mutmut (their tests take a second), which (re)generates the
mutants and the stats of which tests reach each function; it then runs each sampled
mutant's tests itself, in a pytest of its own with the mutant switched on
(MUTANT_UNDER_TEST, as mutmut's own runner does), the fixture-heavy files last, stopping at
the first failure, and writes the verdict into mutmut's results, so `--summary` and
`mutmut show` read it as mutmut's own.

mutmut imports the code it mutates from `src/<package>`, so this copies the two packages flat
into the work tree `.mutmut/` (src/dock_sim, src/dock_interfaces_py), with tests/ and config/,
and runs `mutmut run` there under `nice -n 10`, with bench/mutmut.cfg as its setup.cfg (which
files are mutated, which tests run). Results stay in `.mutmut/mutants/` between runs, and
`mutmut show NAME` or `mutmut browse` in `.mutmut/` show a mutant's diff.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import shutil
import subprocess
import sys
import threading
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
WORK = ROOT / '.mutmut'
# What the work tree holds, from where: mutmut wants the import roots directly under src/.
LAYOUT = {
    'src/dock_sim': 'src/dock_sim/dock_sim',
    'src/dock_interfaces_py': 'src/dock_interfaces_py/dock_interfaces_py',
    'tests': 'tests',
    'config': 'config',
}
# mutmut's exit codes (mutmut/stats.py, status_by_exit_code), as this summary names them.
STATUS = {0: 'survived', 1: 'killed', 3: 'killed', 5: 'no tests', 33: 'no tests',
          34: 'skipped', 36: 'timeout', 24: 'timeout', -24: 'timeout', 152: 'timeout',
          255: 'timeout', 37: 'caught by type check', -11: 'segfault', -9: 'segfault',
          38: 'too slow'}


# Test files whose module fixtures do the work their tests' measured time leaves out: run
# last (test_golden: two TABLE II case-2 runs; test_analysis: it records bags).
FIXTURE_HEAVY = ('tests/test_golden.py', 'tests/test_analysis.py')
# A mutant whose tests run longer than this many times their measured time (plus the
# fixtures' allowance) is stopped and counted as killed, 'too slow': it made the code slower
# (mutmut's own 'timeout' is a CPU limit that a fixture can reach, so a sample runs it again).
TIMEOUT_FACTOR = 3.0
FIXTURE_ALLOWANCE_S = 600.0
EXIT_TOO_SLOW = 38      # not one of mutmut's codes
# The statuses a sample still has to run: never run, or stopped by mutmut's CPU limit.
PENDING = ('not checked', 'timeout')


def prepare(fresh: bool) -> None:
    """Copy the sources, tests and config into the work tree (mtimes kept, so mutmut sees
    which files changed since its last run)."""
    if fresh and WORK.exists():
        shutil.rmtree(WORK)
    WORK.mkdir(exist_ok=True)
    ignore = shutil.ignore_patterns('__pycache__', '*.pyc', '.pytest_cache', '.hypothesis')
    for target, source in LAYOUT.items():
        destination = WORK / target
        if destination.exists():
            shutil.rmtree(destination)
        shutil.copytree(ROOT / source, destination, ignore=ignore)
    shutil.copy2(ROOT / 'bench' / 'mutmut.cfg', WORK / 'setup.cfg')


def results() -> dict[str, dict[str, str]]:
    """Mutant name -> status, per mutated file, from mutmut's .meta files."""
    out: dict[str, dict[str, str]] = {}
    for meta in sorted((WORK / 'mutants').rglob('*.py.meta')):
        codes = json.loads(meta.read_text())['exit_code_by_key']
        name = str(meta.relative_to(WORK / 'mutants')).removesuffix('.meta')
        out[name] = {k: STATUS.get(v, 'not checked' if v is None else f'exit {v}')
                     for k, v in sorted(codes.items())}
    return out


def draw(name: str) -> float:
    """Mutant `name`'s fixed draw in [0, 1): its name's hash."""
    return int.from_bytes(hashlib.sha256(name.encode()).digest()[:8], 'big') / 2.0 ** 64


def in_sample(name: str, fraction: float) -> bool:
    """Whether mutant `name` is in the `fraction` sample."""
    return draw(name) < fraction


def complete_fraction(by_file: dict[str, dict[str, str]]) -> float:
    """The largest sample fraction whose every mutant has a result: a sample run goes in
    the order of the draws, so when it is stopped early, what it ran is this sample."""
    pending = [draw(k) for statuses in by_file.values() for k, s in statuses.items()
               if s in PENDING]
    return min(pending, default=1.0)


def sampled(by_file: dict[str, dict[str, str]], fraction: float) -> dict[str, dict[str, str]]:
    return {name: {k: s for k, s in statuses.items() if in_sample(k, fraction)}
            for name, statuses in by_file.items()}


def wilson_lower_bound(killed: int, n: int, z: float = 1.96) -> float:
    """The lower end of the Wilson score interval (95 % at z 1.96) for a kill rate killed/n
    measured on a random sample: the interval stays inside [0, 1] near a rate of 1."""
    if n == 0:
        return float('nan')
    p = killed / n
    centre = p + z * z / (2 * n)
    spread = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return (centre - spread) / (1 + z * z / n)


def summary(by_file: dict[str, dict[str, str]]) -> str:
    """A Markdown table of the counts per file, then every mutant not killed."""
    lines = ['| file | mutants | killed | survived | other | killed % |',
             '| --- | ---: | ---: | ---: | ---: | ---: |']
    total: Counter[str] = Counter()
    for name, statuses in by_file.items():
        counts = Counter(statuses.values())
        total += counts
        lines.append(_row(name, counts))
    lines.append(_row('**all**', total))
    left = [f'- `{k}`: {s}' for statuses in by_file.values() for k, s in statuses.items()
            if s != 'killed']
    return '\n'.join(lines + ['', f'Not killed ({len(left)}):', *left]) + '\n'


def _row(name: str, counts: Counter[str]) -> str:
    n = sum(counts.values())
    killed, survived = counts['killed'], counts['survived']
    share = f'{100.0 * killed / n:.1f}' if n else '-'
    return f'| {name} | {n} | {killed} | {survived} | {n - killed - survived} | {share} |'


def sample_note(by_file: dict[str, dict[str, str]], fraction: float) -> str:
    """The sample's kill rate, a mutant too slow counted as killed (its tests did not pass),
    and the lower end of its 95 % interval."""
    done = Counter(s for statuses in by_file.values() for s in statuses.values()
                   if s not in PENDING)
    n = sum(done.values())
    caught = done['killed'] + done['too slow'] + done['segfault']
    return (f'\nSample {fraction:g}: {n} mutants run, {caught} killed (or too slow) '
            f'({100.0 * caught / n if n else float("nan"):.1f} %; 95 % lower bound '
            f'{100.0 * wilson_lower_bound(caught, n):.1f} %, before the survivors judged '
            f'equivalent are set aside).\n')


def run_by_hand(names: list[str], jobs: int) -> None:
    """Run each mutant's covering tests in a pytest of its own (see the module docstring)
    and record its exit code in mutmut's .meta file."""
    mutants = WORK / 'mutants'
    stats = json.loads((mutants / 'mutmut-stats.json').read_text())
    tests_of, duration = stats['tests_by_mangled_function_name'], stats['duration_by_test']
    lock = threading.Lock()
    done = Counter()

    def one(name: str) -> None:
        tests = sorted(tests_of.get(name.rsplit('__mutmut_', 1)[0], ()),
                       key=lambda t: (t.split('::')[0] in FIXTURE_HEAVY, duration[t]))
        if not tests:
            code = 33
        else:
            limit = TIMEOUT_FACTOR * (sum(duration[t] for t in tests) + FIXTURE_ALLOWANCE_S)
            env = dict(os.environ, MUTANT_UNDER_TEST=name, PYTHONPATH='src')
            command = ['nice', '-n', '10', sys.executable, '-m', 'pytest', '--rootdir=.',
                       '-x', '-q', '-p', 'no:cacheprovider', '-p', 'no:randomly', *tests]
            try:
                code = subprocess.run(command, cwd=mutants, env=env, capture_output=True,
                                      timeout=limit, check=False).returncode
            except subprocess.TimeoutExpired:
                code = EXIT_TOO_SLOW
        with lock:
            _record(name, code)
            done[STATUS.get(code, f'exit {code}')] += 1
            print(f'mutate: {sum(done.values())}/{len(names)} {name}: '
                  f'{STATUS.get(code, f"exit {code}")}', flush=True)

    start = time.monotonic()
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        list(pool.map(one, names))
    print(f'mutate: {len(names)} mutants in {time.monotonic() - start:.0f} s: '
          + ', '.join(f'{n} {s}' for s, n in sorted(done.items())), flush=True)


def _record(name: str, code: int) -> None:
    """Write mutant `name`'s exit code into the .meta file that lists it."""
    for meta in (WORK / 'mutants').rglob('*.py.meta'):
        doc = json.loads(meta.read_text())
        if name in doc['exit_code_by_key']:
            doc['exit_code_by_key'][name] = code
            temporary = meta.with_suffix('.tmp')
            temporary.write_text(json.dumps(doc, indent=4))
            temporary.replace(meta)
            return
    raise KeyError(f'mutant {name} is in no .meta file under {WORK / "mutants"}')


def run_mutmut(jobs: int, names: list[str]) -> int:
    mutmut = Path(sys.executable).with_name('mutmut')
    command = ['nice', '-n', '10', str(mutmut), 'run', '--max-children', str(jobs), *names]
    status = subprocess.run(command, cwd=WORK, check=False).returncode
    if status != 0:
        print(f'mutate: mutmut run exited {status}', file=sys.stderr)
    return status


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--fresh', action='store_true', help='forget earlier results')
    parser.add_argument('--summary', action='store_true', help='only print the summary')
    parser.add_argument('--jobs', type=int, default=1, help='mutants run in parallel')
    parser.add_argument('--sample', type=float, metavar='F',
                        help='only the mutants of the fixed sample F, in (0, 1]')
    parser.add_argument('mutants', nargs='*', help='mutmut name patterns (default: all)')
    args = parser.parse_args(argv)
    if args.sample is not None and not 0.0 < args.sample <= 1.0:
        parser.error(f'--sample {args.sample}: a fraction in (0, 1] is needed')
    if args.sample is not None and args.mutants:
        parser.error('--sample draws from every mutant: give no name patterns with it')
    if not args.summary:
        prepare(args.fresh)
        if args.sample is None:
            status = run_mutmut(args.jobs, args.mutants)
            if status != 0:
                return status
        else:
            # The cheapest file's mutants, by mutmut: it (re)generates every mutant, resets
            # those of changed functions, and refreshes the stats of which tests reach what.
            status = run_mutmut(args.jobs, ['dock_sim.core.scenarios.*'])
            if status != 0:
                return status
            # Timeouts are run again: mutmut's CPU limit may have stopped them in a fixture.
            names = sorted((k for statuses in sampled(results(), args.sample).values()
                            for k, s in statuses.items() if s in PENDING), key=draw)
            run_by_hand(names, args.jobs)
    by_file = results()
    if args.sample is not None:
        complete = complete_fraction(sampled(by_file, args.sample))
        if complete < args.sample:
            print(f'mutate: the sample {args.sample:g} is not run through; the sample '
                  f'{complete:.4f} is (summarised)', file=sys.stderr)
            args.sample = complete
        by_file = sampled(by_file, args.sample)
    text = summary(by_file)
    if args.sample is not None:
        text += sample_note(by_file, args.sample)
    (WORK / 'summary.md').write_text(text)
    sys.stdout.write(text)
    return 0


if __name__ == '__main__':
    sys.exit(main())
