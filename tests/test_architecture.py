"""Pure code stays pure: the robot model, gaits and simulator import no web, database or hardware module."""

import subprocess
import sys

import pytest

FORBIDDEN = ("fastapi", "starlette", "sqlalchemy", "alembic", "serial", "dynamixel_sdk", "uvicorn")


@pytest.mark.parametrize(
    "module", ["burrowlab.robot.body", "burrowlab.robot.gaits", "burrowlab.robot.sensing", "burrowlab.sim"]
)
def test_pure_modules_import_nothing_impure(module):
    code = (
        f"import sys, {module}; print(','.join(sorted({{m.split('.')[0] for m in sys.modules}} & set({FORBIDDEN!r}))))"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "", f"{module} pulls in {result.stdout.strip()}"
