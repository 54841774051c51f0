"""Property tests (Hypothesis) of people-written text and CSV-like input: names and notes of any characters are
stored and read back verbatim, never reach SQL as SQL, and leave the CSV export spreadsheet-safe."""

from __future__ import annotations

import csv
import io
import sqlite3

from burrowlab.trials.export import FORMULA_TRIGGERS, spreadsheet_safe
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

text = st.text(alphabet=st.characters(exclude_categories=["Cs"]), max_size=200)
nasty = st.sampled_from(
    [
        "'; DROP TABLE trials; --",
        '=HYPERLINK("http://x")',
        "+1+2",
        "-2+3",
        "@SUM(A1)",
        "\t=1",
        "\r=1",
        'a,"b"\nc',
        "1,2,3",
        "\x00",
        "Robert'); DELETE FROM samples;--",
    ]
)
some_text = nasty | text


@settings(max_examples=300, deadline=None)
@given(some_text)
def test_escaped_cells_never_start_a_formula_and_lose_nothing(value):
    cell = spreadsheet_safe(value)
    assert not cell.startswith(FORMULA_TRIGGERS)
    assert cell == value or cell == "'" + value
    buffer = io.StringIO()
    csv.writer(buffer).writerow([cell])
    assert next(csv.reader(io.StringIO(buffer.getvalue()))) == [cell]


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=some_text, notes=some_text)
def test_any_name_and_notes_are_stored_verbatim_and_exported_safely(client, data_dir, name, notes):
    client.post("/api/queue/pause")
    created = client.post("/api/batches", json={"strategy": "random", "name": name, "notes": notes, "count": 1})
    assert created.status_code == 201, created.text
    batch = client.get(f"/api/batches/{created.json()['id']}").json()
    assert (batch["name"], batch["notes"]) == (name, notes)
    rows = list(csv.DictReader(io.StringIO(client.get("/api/batches.csv").text)))
    row = next(r for r in rows if int(r["batch_id"]) == batch["id"])
    assert (row["name"], row["notes"]) == (spreadsheet_safe(name), spreadsheet_safe(notes))
    with sqlite3.connect(data_dir / "burrowlab.db") as db:
        assert db.execute("PRAGMA integrity_check").fetchone() == ("ok",)
        tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    assert {"batches", "trials", "samples"} <= tables


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(some_text, min_size=1, max_size=3))
def test_csv_like_id_lists_are_parsed_or_refused_never_run(client, raw):
    response = client.get("/api/datasets/samples.csv", params=[("trial_ids", value) for value in raw])
    parts = [p.strip() for value in raw for p in value.split(",") if p.strip()]
    if all(p.isdigit() and 1 <= int(p) < 2**63 for p in parts) and len(parts) <= 10_000:
        assert response.status_code == 200, response.text
    else:
        assert response.status_code == 422
        assert response.json()["detail"][0]["loc"] == ["query", "trial_ids"]
