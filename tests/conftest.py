"""Shared fixtures: the NASA reference files (CI has ../shared beside the checkout)."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared"
HL20_DML = SHARED / "reference" / "hl20" / "HL20_aero.dml"
HL20_README = SHARED / "reference" / "hl20" / "README.md"


@pytest.fixture(scope="session")
def dave_model():
    from flightctl import daveml

    if not HL20_DML.is_file():
        pytest.fail(f"NASA reference model missing: {HL20_DML}")
    return daveml.load(HL20_DML)
