"""Shared by the Pinocchio cross-checks: the `smcspo` binary they run.

It is `SMCSPO_BIN` if set, else `$CARGO_TARGET_DIR/release/smcspo` when that exists, else
`target/release/smcspo` under the package root. A missing binary fails the tests (never skips).
"""

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def smcspo_bin() -> Path:
    if os.environ.get("SMCSPO_BIN"):
        return Path(os.environ["SMCSPO_BIN"])
    if os.environ.get("CARGO_TARGET_DIR"):
        p = Path(os.environ["CARGO_TARGET_DIR"]) / "release" / "smcspo"
        if p.exists():
            return p
    return ROOT / "target" / "release" / "smcspo"


@pytest.fixture(scope="session")
def binary() -> Path:
    b = smcspo_bin()
    if not b.is_file() or not os.access(b, os.X_OK):
        pytest.fail(
            f"smcspo binary not found at {b}: run `cargo build --release --bin smcspo` "
            "(or set SMCSPO_BIN)"
        )
    return b
