"""Static typing: both packages pass mypy in strict mode (settings in tests/mypy.ini)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = [ROOT / 'src' / 'dock_interfaces_py' / 'dock_interfaces_py',
            ROOT / 'src' / 'dock_sim' / 'dock_sim']


def test_both_packages_pass_mypy_strict() -> None:
    result = subprocess.run(
        [sys.executable, '-m', 'mypy', '--config-file', str(ROOT / 'tests' / 'mypy.ini'),
         *map(str, PACKAGES)], cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stdout + result.stderr
