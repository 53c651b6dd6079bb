"""colcon builds both packages into the layout `ros2 run` looks in."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def console_scripts() -> list[str]:
    text = (ROOT / 'src' / 'dock_sim' / 'setup.py').read_text()
    return re.findall(r"'([\w-]+) = dock_sim[\w.]*:\w+'", text)


@pytest.fixture(scope='module')
def install(tmp_path_factory: pytest.TempPathFactory) -> Path:
    work = tmp_path_factory.mktemp('ws')
    colcon = Path(sys.executable).with_name('colcon')
    done = subprocess.run(
        [str(colcon), '--log-base', str(work / 'log'), 'build', '--base-paths',
         str(ROOT / 'src'), '--build-base', str(work / 'build'), '--install-base',
         str(work / 'install')], capture_output=True, text=True, timeout=600, cwd=work)
    assert done.returncode == 0, done.stdout + done.stderr
    return work / 'install'


def test_executables_are_where_ros2_run_looks(install: Path) -> None:
    scripts = console_scripts()
    assert {'dock-sim', 'simulate'} <= set(scripts)
    for name in scripts:
        exe = install / 'dock_sim' / 'lib' / 'dock_sim' / name
        assert exe.is_file(), exe
        assert exe.stat().st_mode & 0o111
    for package in ('dock_sim', 'dock_interfaces_py'):
        marker = install / package / 'share' / 'ament_index' / 'resource_index' / 'packages'
        assert (marker / package).is_file()
        assert (install / package / 'share' / package / 'package.xml').is_file()
    for config in ('platform.yaml', 'scenarios.yaml'):
        assert (install / 'dock_sim' / 'share' / 'dock_sim' / 'config' / config).is_file()


def test_installed_simulate_runs_from_the_install_tree(install: Path) -> None:
    exe = install / 'dock_sim' / 'lib' / 'dock_sim' / 'simulate'
    script = (f'source {install}/setup.bash && python -c "import dock_sim; '
              f'print(dock_sim.__file__)" && {exe} --set duration=0.05 --json -')
    done = subprocess.run(['bash', '-c', script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 1, done.stderr  # 50 ms does not settle: a failed run, exit 1
    first, _, rest = done.stdout.partition('\n')
    assert first.startswith(str(install)), first
    assert json.loads(rest)['steps'] == 50
