"""The API serves the built dashboard at /, and without a build a page that says how to make one."""

from pathlib import Path

from burrowlab.app import create_app
from fastapi.testclient import TestClient


def test_without_a_build_the_root_explains_how_to_build_it(make_settings, tmp_path):
    with TestClient(create_app(make_settings(frontend_dir=tmp_path / "nothing"))) as client:
        response = client.get("/")
        assert response.status_code == 503 and "make frontend" in response.text
        assert client.get("/api/health").json()["status"] == "ok"


def test_a_build_is_served_at_the_root_and_the_api_still_answers(make_settings, tmp_path):
    dist = Path(tmp_path / "dist")
    (dist / "assets").mkdir(parents=True)
    (dist / "index.html").write_text("<!doctype html><title>BurrowLab</title><div id=page></div>")
    (dist / "assets" / "app.js").write_text("console.log('hi')")
    with TestClient(create_app(make_settings(frontend_dir=dist))) as client:
        assert "BurrowLab" in client.get("/").text
        assert client.get("/assets/app.js").status_code == 200
        assert client.get("/api/queue").json()["state"] == "idle"
        assert client.get("/api/trials/5").status_code == 404
