"""docs/drive-link.md shows the address space the simulator serves, as it is."""

from __future__ import annotations

from pathlib import Path

from app.drive.nodes import METHODS, browse_table

DOCS = Path(__file__).resolve().parents[3] / "docs"


def test_the_docs_print_the_node_table_and_every_method() -> None:
    text = (DOCS / "drive-link.md").read_text()
    assert browse_table() in text, "docs/drive-link.md: regenerate the node table"
    for name, _, _ in METHODS:
        assert f"`EmmaArm.Simulation.{name}`" in text


def test_the_nodeset_export_holds_every_node_of_the_blocks() -> None:
    from app.drive.nodes import FEEDBACK, SETPOINTS

    xml = (DOCS / "drive-nodeset.xml").read_text()
    for spec in (*SETPOINTS, *FEEDBACK):
        assert f's={spec.id}"' in xml, spec.id
