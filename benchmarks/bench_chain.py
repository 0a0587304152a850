"""Chain scaling benchmark, kept as a script for old instructions: now the ``scaling`` section of the harness.

Run ``python -m benchmarks --only scaling [--quick]`` (this script does exactly that).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

if __name__ == "__main__":
    root = Path(__file__).resolve().parents[1]
    sys.exit(
        subprocess.call([sys.executable, "-m", "benchmarks", "--only", "scaling", *sys.argv[1:]], cwd=root)
    )
