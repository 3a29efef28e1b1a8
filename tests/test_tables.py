import csv

from roadside.tables import save_table, to_markdown


def test_save_table_writes_csv_and_markdown(tmp_path):
    rows = [{"name": "a|b", "ap": 91.234567, "pair": (1, 2)}, {"name": "c", "ap": None, "pair": (3, 4)}]
    csv_path, md_path = save_table(rows, tmp_path / "t" / "table", title="T")
    back = list(csv.DictReader(csv_path.open()))
    assert back[0] == {"name": "a|b", "ap": "91.23", "pair": "1, 2"} and back[1]["ap"] == ""
    md = md_path.read_text()
    assert md.startswith("**T**") and "a\\|b" in md and md.count("\n|") == 4


def test_markdown_column_selection():
    assert to_markdown([{"a": 1, "b": 2}], columns=["b"]).splitlines()[2] == "| 2 |"
