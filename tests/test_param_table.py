"""The one parameter table (formulations.core.scenario.PARAMETERS): its rows are the
fields of ``Params`` in order, and docs/model.md section 10 is what scripts/param_table.py
writes from it."""

from dataclasses import fields
from pathlib import Path

from formulations.core import scenario as sc
from formulations.core.model import Params
from tests.support import load_script

ROOT = Path(__file__).resolve().parents[1]


def _script():
    return load_script("param_table")


def test_rows_are_the_params_fields_in_order():
    assert [p.name for p in sc.PARAMETERS] == [f.name for f in fields(Params)]


def test_ranges_and_optional_parameters_follow_from_the_table():
    assert sc.RANGES == {p.name: p.range for p in sc.PARAMETERS}
    assert sc.OPTIONAL_PARAMS == {p.name for p in sc.PARAMETERS if p.optional}
    assert all(p.doc for p in sc.PARAMETERS)


def test_docs_model_md_holds_the_generated_table():
    script = _script()
    doc = script.DOC.read_text()
    assert doc.count(script.BEGIN) == 1 and doc.count(script.END) == 1
    assert script.with_table(doc) == doc, "docs/model.md is out of date: run python scripts/param_table.py"


def test_every_range_is_in_the_docs_row_of_its_parameter():
    """Independent of the writer: each row's last cell starts with the range the code enforces."""
    doc = (ROOT / "docs" / "model.md").read_text()
    for p in sc.PARAMETERS:
        line = next(row for row in doc.splitlines() if row.startswith(f"| `{p.name}` |"))
        assert line.rsplit(" | ", 1)[1].replace("\\|", "|").startswith(p.range.text())
