"""Whether requests need a token: ``BURROWLAB_AUTH=auto|on|off`` and the address the server binds."""

from __future__ import annotations

import ipaddress
import logging
from dataclasses import dataclass
from typing import Literal

AuthMode = Literal["auto", "on", "off"]


def is_loopback(host: str) -> bool:
    if host.strip().lower() in ("localhost", "localhost.localdomain"):
        return True
    try:
        return ipaddress.ip_address(host.strip().strip("[]")).is_loopback
    except ValueError:
        return False  # a host name other than localhost may resolve to anything: treat it as public


@dataclass(frozen=True)
class AuthPolicy:
    enabled: bool
    reason: str
    log_level: int

    @classmethod
    def resolve(cls, mode: AuthMode, host: str) -> AuthPolicy:
        loopback = is_loopback(host)
        if mode == "on":
            return cls(
                True, f"auth is on (BURROWLAB_AUTH=on): every request needs a token, bound to {host}", logging.INFO
            )
        if mode == "off":
            if loopback:
                return cls(False, f"auth is off (BURROWLAB_AUTH=off), bound to loopback {host}", logging.INFO)
            return cls(
                False,
                f"auth is OFF on non-loopback address {host} (BURROWLAB_AUTH=off): anyone who can reach this port "
                "can move the robot and delete data",
                logging.WARNING,
            )
        if loopback:
            return cls(
                False,
                f"auth is off: bound to loopback {host} (BURROWLAB_AUTH=auto); binding any other address turns it on",
                logging.INFO,
            )
        return cls(True, f"auth is on: bound to {host}, not loopback (BURROWLAB_AUTH=auto)", logging.INFO)
