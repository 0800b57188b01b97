"""Shared by the examples: the --quick flag (small settings, used by tests/test_examples.py) and --out."""

from __future__ import annotations

import argparse
from pathlib import Path


def args(doc: str) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=doc.strip().splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small settings (a few seconds)")
    ap.add_argument("--out", default="example-out", help="folder for the files the example writes")
    a = ap.parse_args()
    Path(a.out).mkdir(parents=True, exist_ok=True)
    return a
