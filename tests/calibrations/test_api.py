import pytest


def test_a_new_lab_starts_with_the_paper_calibration(client):
    (paper,) = client.get("/api/calibrations").json()
    assert paper["k"] == 8333.0 and paper["active"] is True and paper["id"] == 1


def test_fit_k_from_points_and_activate_it(client):
    points = [[8000 / h, h] for h in (10.0, 20.0, 40.0, 60.0)]
    created = client.post("/api/calibrations", json={"name": "bench fit", "points": points})
    assert created.status_code == 201
    body = created.json()
    assert body["k"] == pytest.approx(8000.0) and body["rmse_cm"] == pytest.approx(0, abs=1e-9)
    assert body["n_points"] == 4 and body["active"] is True
    listed = client.get("/api/calibrations").json()
    assert [c["active"] for c in listed] == [False, True]


def test_a_calibration_can_be_stored_without_activating_it(client):
    client.post("/api/calibrations", json={"name": "spare", "k": 9000, "activate": False})
    assert [c["active"] for c in client.get("/api/calibrations").json()] == [True, False]


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"name": "x"}, "k"),
        ({"name": "x", "k": 1, "points": [[1, 2], [3, 4]]}, "points"),
        ({"name": "x", "k": -3}, "k"),
        ({"name": "x", "k": 0}, "k"),
        ({"name": "", "k": 5}, "name"),
        ({"name": "x", "points": [[100, 10]]}, "points"),
        ({"name": "x", "points": [[100, 10], [-1, 5]]}, "points"),
        ({"name": "x", "points": [[100, 10], [50]]}, "points"),
        ({"name": "x", "k": 5, "unit": "gauss"}, "unit"),
    ],
)
def test_bad_calibrations_are_422_and_change_nothing(client, body, field):
    response = client.post("/api/calibrations", json=body)
    assert response.status_code == 422
    detail = response.json()["detail"]
    assert any(field in map(str, e["loc"]) or field in e["msg"] for e in detail), detail
    assert len(client.get("/api/calibrations").json()) == 1
