"""The committed aircraft is exactly what the converter makes from NASA's file (byte for byte), and
NASA's file is the one NASA distributes, with its notice beside it."""

import hashlib
import subprocess
import sys

from conftest import HL20_DML, HL20_DML_SHA256, ROOT


def test_nasa_model_is_the_distributed_file_with_its_notice():
    assert hashlib.sha256(HL20_DML.read_bytes()).hexdigest() == HL20_DML_SHA256
    notice = (HL20_DML.parent / "NOTICE.md").read_text()
    assert "NASA Open Source Agreement version 1.3" in notice and HL20_DML_SHA256 in notice
    head = (ROOT / "aircraft" / "hl20" / "hl20.xml").read_text()[:400]
    assert "aircraft/hl20/source/HL20_aero.dml" in head and "NOTICE.md" in head  # names its source and notice


def test_generated_aircraft_is_committed_byte_for_byte(tmp_path):
    out = tmp_path / "hl20.xml"
    subprocess.run(
        [sys.executable, str(ROOT / "tools" / "gen_hl20.py"), "--dml", str(HL20_DML), "--out", str(out)],
        check=True,
        capture_output=True,
    )
    assert out.read_bytes() == (ROOT / "aircraft" / "hl20" / "hl20.xml").read_bytes()


def test_every_dml_table_is_in_the_aircraft_once_and_the_totals_are_published(dave_model):
    text = (ROOT / "aircraft" / "hl20" / "hl20.xml").read_text()
    assert text.count("<table>") == len(dave_model.functions) == 241  # inlined where read, none twice
    for var_id in dave_model.functions:  # each marked with its DAVE-ML name (negated ones as "minus")
        assert text.count(f" {var_id}: DAVE-ML ") == 1, var_id
    for name in ("CL", "CD", "CY", "Cl", "Cm", "Cn"):
        assert f'<function name="aero/hl20/{name}">' in text
    assert "<table name=" not in text  # a named table would be a property JSBSim binds and updates


def test_mass_properties_from_the_reference(tmp_path):
    import xml.etree.ElementTree as ET

    root = ET.parse(ROOT / "aircraft" / "hl20" / "hl20.xml").getroot()
    mb = root.find("mass_balance")
    assert float(mb.find("emptywt").text) == 19100.0  # TM-107580
    assert [float(mb.find(k).text) for k in ("ixx", "iyy", "izz")] == [7512.0, 33594.0, 35644.0]
    cg = float(mb.find("location/x").text)
    rp = float(root.find("metrics/location[@name='AERORP']/x").text)
    assert cg == 0.555 * 28.24 * 12  # 188.08 in
    assert rp == 0.54 * 28.24 * 12  # NASA's moment reference point, 182.99 in
