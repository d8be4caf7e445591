"""Constants the tests share (importable from any test folder: ``pythonpath`` in pyproject.toml)."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / "urdf"

#: Table 1 of the paper.
TABLE1 = dict(m1=1.0, m2=1.0, l1=1.0, l2=1.0, lc1=0.5, lc2=0.5, I1=0.2, I2=1.0, g=9.8)
