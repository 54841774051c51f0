"""Access control: scopes on every operation, 401/403, tokens in streams, the auth policy, CORS, the CLI."""

from __future__ import annotations

import logging
import sqlite3
import subprocess
import sys

import pytest
from burrowlab.auth import service as tokens
from burrowlab.auth.deps import RedactTokens
from burrowlab.auth.models import Scope
from burrowlab.auth.policy import AuthPolicy
from burrowlab.db import make_engine, make_sessionmaker
from starlette.websockets import WebSocketDisconnect

OPEN_PATHS = {"/api/health"}  # for probes; it says only whether the service is up


def make_token(data_dir, scope: Scope, name: str = "tester") -> str:
    engine = make_engine(f"sqlite:///{data_dir / 'burrowlab.db'}")
    with make_sessionmaker(engine).begin() as session:
        _, secret = tokens.create_token(session, name=name, scope=scope)
    engine.dispose()
    return secret


def bearer(token: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"}


def operations(client) -> list[tuple[str, str]]:
    schema = client.get("/openapi.json").json()
    found = []
    for path, methods in schema["paths"].items():
        if path in OPEN_PATHS:
            continue
        concrete = path.replace("{alias}", "champion")
        while "{" in concrete:
            start = concrete.index("{")
            concrete = concrete[:start] + "1" + concrete[concrete.index("}") + 1 :]
        found.extend((method.upper(), concrete) for method in methods)
    return found


@pytest.fixture
def secured(make_client):
    return make_client(auth="on")


def test_every_operation_but_health_needs_a_token(secured):
    ops = operations(secured)
    assert len(ops) > 35
    for method, path in ops:
        response = secured.request(method, path, json={})
        assert response.status_code == 401, (method, path, response.text)
        assert response.headers["www-authenticate"] == "Bearer"
        assert "token" in response.json()["detail"]
    assert secured.get("/api/health").status_code == 200


def test_a_read_token_reads_everything_and_changes_nothing(secured, data_dir):
    read = bearer(make_token(data_dir, Scope.read))
    for method, path in operations(secured):
        response = secured.request(method, path, headers=read, json={})
        if method == "GET" and path != "/api/tokens":  # listing tokens is for admins
            assert response.status_code not in (401, 403), (method, path, response.text)
        else:
            assert response.status_code == 403, (method, path, response.text)
            assert "needs the" in response.json()["detail"]
    assert secured.get("/api/batches", headers=read).json() == []


def test_operate_runs_the_robot_and_admin_alone_deletes_calibrates_reboots_and_issues_tokens(secured, data_dir):
    operate, admin = bearer(make_token(data_dir, Scope.operate)), bearer(make_token(data_dir, Scope.admin))
    batch = secured.post("/api/batches", headers=operate, json={"strategy": "random", "duration_s": 1, "rate_hz": 5})
    assert batch.status_code == 201
    assert secured.post("/api/queue/pause", headers=operate).status_code == 200
    assert secured.post("/api/robot/estop", headers=operate).json()["estop"] is True  # always allowed to operate
    assert secured.post("/api/robot/estop/clear", headers=operate).status_code == 200
    calibration = {"name": "bench", "points": [[10.0, 800.0], [20.0, 400.0]]}
    admin_only = [
        ("POST", "/api/calibrations", calibration),
        ("POST", "/api/robot/reboot", None),
        ("DELETE", "/api/models/1", None),
        ("GET", "/api/tokens", None),
        ("POST", "/api/tokens", {"name": "bob", "scope": "read"}),
        ("DELETE", "/api/tokens/1", None),
    ]
    for method, path, body in admin_only:
        response = secured.request(method, path, headers=operate, json=body)
        assert response.status_code == 403, (method, path)
        assert "needs the admin scope" in response.json()["detail"]
    assert secured.post("/api/calibrations", headers=admin, json=calibration).status_code == 201
    created = secured.post("/api/tokens", headers=admin, json={"name": "bob", "scope": "read"})
    assert created.status_code == 201
    assert secured.get("/api/auth/whoami", headers=bearer(created.json()["token"])).json()["name"] == "bob"
    assert "token" not in secured.get("/api/tokens", headers=admin).json()[0]


def test_bad_revoked_and_malformed_tokens_are_401(secured, data_dir):
    secret = make_token(data_dir, Scope.admin)
    assert secured.get("/api/trials", headers=bearer(secret)).status_code == 200
    for headers in (bearer("blt_not-a-token"), bearer(""), {"Authorization": f"Basic {secret}"}, bearer(secret + "x")):
        assert secured.get("/api/trials", headers=headers).status_code == 401
    token_id = secured.get("/api/auth/whoami", headers=bearer(secret)).json()["token_id"]
    other = make_token(data_dir, Scope.admin, "other")
    assert secured.delete(f"/api/tokens/{token_id}", headers=bearer(other)).json()["revoked_at"] is not None
    revoked = secured.get("/api/trials", headers=bearer(secret))
    assert revoked.status_code == 401 and "revoked" in revoked.json()["detail"]


def test_tokens_are_stored_only_as_hashes(data_dir):
    secret = make_token(data_dir, Scope.read)
    with sqlite3.connect(data_dir / "burrowlab.db") as db:
        stored = db.execute("SELECT token_sha256 FROM api_tokens").fetchall()
    assert stored == [(tokens.digest(secret),)]
    raw = b"".join(p.read_bytes() for p in data_dir.iterdir() if p.name.startswith("burrowlab.db"))
    assert secret.encode() not in raw


def test_a_token_in_the_url_opens_downloads_but_never_changes_anything(secured, data_dir):
    secret = make_token(data_dir, Scope.admin)
    assert secured.get(f"/api/datasets/samples.csv?access_token={secret}").status_code == 200
    refused = secured.post(f"/api/queue/pause?access_token={secret}")
    assert refused.status_code == 401


def test_the_event_stream_and_the_live_socket_check_tokens(secured, data_dir):
    secret = make_token(data_dir, Scope.read)
    assert secured.get("/api/jobs/1/events").status_code == 401
    assert secured.get(f"/api/jobs/1/events?access_token={secret}").status_code == 404  # past auth: no such job
    for query in ("", "?access_token=blt_wrong"):
        with secured.websocket_connect(f"/api/live{query}") as socket, pytest.raises(WebSocketDisconnect) as closed:
            socket.receive_json()
        assert closed.value.code == 4401
    with secured.websocket_connect(f"/api/live?access_token={secret}") as socket:
        assert socket.receive_json()["type"] == "schema"


def test_auth_off_admits_everyone(client):
    assert client.get("/api/auth/whoami").json() == {
        "name": "anonymous (auth off)",
        "scope": "admin",
        "token_id": None,
        "auth_enabled": False,
    }


@pytest.mark.parametrize(
    ("mode", "host", "enabled", "level"),
    [
        ("auto", "127.0.0.1", False, logging.INFO),
        ("auto", "localhost", False, logging.INFO),
        ("auto", "::1", False, logging.INFO),
        ("auto", "0.0.0.0", True, logging.INFO),
        ("auto", "192.168.1.20", True, logging.INFO),
        ("auto", "lab-pc.local", True, logging.INFO),
        ("on", "127.0.0.1", True, logging.INFO),
        ("off", "127.0.0.1", False, logging.INFO),
        ("off", "0.0.0.0", False, logging.WARNING),
    ],
)
def test_the_auth_policy(mode, host, enabled, level):
    policy = AuthPolicy.resolve(mode, host)
    assert (policy.enabled, policy.log_level) == (enabled, level)
    assert host in policy.reason


def test_start_up_says_whether_auth_is_on(make_client, caplog, tmp_path):
    with caplog.at_level(logging.INFO, logger="burrowlab.app"):
        make_client()
        public = make_client(host="0.0.0.0", data_dir=tmp_path / "public")
        make_client(host="0.0.0.0", auth="off", data_dir=tmp_path / "open")
    messages = [(r.levelno, r.getMessage()) for r in caplog.records if r.name == "burrowlab.app"]
    assert (logging.INFO, next(m for _, m in messages if "loopback 127.0.0.1" in m)) in messages
    assert any(level == logging.WARNING and "OFF on non-loopback address 0.0.0.0" in m for level, m in messages)
    assert public.get("/api/trials").status_code == 401


def test_cors_is_closed_unless_origins_are_named(make_client, tmp_path):
    preflight = {"Origin": "https://evil.example", "Access-Control-Request-Method": "POST"}
    closed = make_client()
    assert "access-control-allow-origin" not in closed.options("/api/batches", headers=preflight).headers
    assert (
        "access-control-allow-origin"
        not in closed.get("/api/trials", headers={"Origin": "https://evil.example"}).headers
    )
    opened = make_client(cors_origins=["https://lab.example"], data_dir=tmp_path / "cors")
    allowed = opened.options("/api/batches", headers={**preflight, "Origin": "https://lab.example"})
    assert allowed.headers["access-control-allow-origin"] == "https://lab.example"
    assert "access-control-allow-origin" not in opened.options("/api/batches", headers=preflight).headers


def test_tokens_in_urls_are_redacted_from_the_access_log():
    record = logging.LogRecord(
        "uvicorn.access",
        logging.INFO,
        __file__,
        1,
        '%s - "%s %s HTTP/%s" %d',
        ("127.0.0.1:5000", "GET", "/api/datasets/samples.csv?strategy=random&access_token=blt_secret", "1.1", 200),
        None,
    )
    RedactTokens().filter(record)
    assert "blt_secret" not in record.getMessage() and "access_token=***" in record.getMessage()


def test_the_cli_creates_a_token_that_the_api_accepts(make_client, data_dir):
    created = subprocess.run(
        [sys.executable, "-m", "burrowlab", "token", "create", "--scope", "operate", "--name", "alice"],
        capture_output=True,
        text=True,
        env={"BURROWLAB_DATA_DIR": str(data_dir), "PATH": "/usr/bin:/bin"},
        check=True,
    )
    secret = created.stdout.strip().splitlines()[-1]
    assert secret.startswith("blt_") and " " not in secret
    secured = make_client(auth="on")
    assert secured.get("/api/auth/whoami", headers=bearer(secret)).json()["scope"] == "operate"
    listed = subprocess.run(
        [sys.executable, "-m", "burrowlab", "token", "list", "--data-dir", str(data_dir)],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "alice\toperate" in listed.stdout and secret not in listed.stdout
    bad = subprocess.run(
        [
            sys.executable,
            "-m",
            "burrowlab",
            "token",
            "create",
            "--scope",
            "root",
            "--name",
            "x",
            "--data-dir",
            str(data_dir),
        ],
        capture_output=True,
        text=True,
    )
    assert bad.returncode == 2 and "--scope" in bad.stderr
    revoked = subprocess.run(
        [sys.executable, "-m", "burrowlab", "token", "revoke", "1", "--data-dir", str(data_dir)],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "revoked token 1" in revoked.stdout
    assert secured.get("/api/auth/whoami", headers=bearer(secret)).status_code == 401
