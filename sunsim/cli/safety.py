"""Checks the commands make before any work: outputs, the Dask scheduler address.

- Outputs: every file a command writes (the main output and those derived from it: ``.md``,
  ``.png``) must be a regular file or absent, every folder (``.points/``, ``.plots/``,
  ``.parts/``) a folder or absent (:func:`sunsim.atomic.check_writable`), before the run.
- ``--scheduler``: ``tcp://HOST:PORT`` (or ``tls://``), and reachable, before the run (an
  unreachable one would leave an empty result and a lock behind after Dask's timeout).
"""

from __future__ import annotations

import socket
from collections.abc import Iterable
from pathlib import Path

from sunsim.atomic import check_writable
from sunsim.errors import SunsimInputError

#: Seconds to wait for the scheduler's port before refusing the address.
CONNECT_TIMEOUT_S = 5.0
SCHEMES = ("tcp", "tls")


def check_outputs(output: Path, field: str = "--output", *, files: Iterable[str] = (),
                  folders: Iterable[str] = ()) -> None:
    """``output`` and the files (``files``: suffixes) and folders (``folders``: suffixes)
    beside it are writable, and none of them replaces something it should not."""
    check_writable(output, field)
    for suffix in files:
        check_writable(output.with_suffix(suffix), field)
    for suffix in folders:
        check_writable(output.with_suffix(suffix), field, folder=True)


def parse_scheduler(address: str, field: str = "--scheduler") -> tuple[str, int]:
    """``tcp://HOST:PORT`` -> (host, port); one line naming ``field`` otherwise."""
    text = address.strip()
    scheme, sep, rest = text.partition("://")
    if not sep or scheme not in SCHEMES:
        raise SunsimInputError(f"expected tcp://HOST:PORT, got '{address}'", field=field)
    host, colon, port_text = rest.rstrip("/").rpartition(":")
    host = host.strip("[]")
    if not colon or not host or any(c in host for c in "/@ ?#"):
        raise SunsimInputError(f"expected tcp://HOST:PORT, got '{address}'", field=field)
    try:
        port = int(port_text)
    except ValueError:
        port = -1
    if not 1 <= port <= 65535:
        raise SunsimInputError(f"expected a port 1..65535 in tcp://HOST:PORT, got '{address}'",
                               field=field)
    return host, port


def check_scheduler(address: str | None, field: str = "--scheduler", *,
                    connect: bool = True) -> None:
    """A well-formed address (always) that accepts a connection (with ``connect``)."""
    if address is None:
        return
    host, port = parse_scheduler(address, field)
    if not connect:
        return
    try:
        with socket.create_connection((host, port), timeout=CONNECT_TIMEOUT_S):
            pass
    except OSError as exc:
        why = exc.strerror or type(exc).__name__.replace("Error", "").lower() or str(exc)
        raise SunsimInputError(f"cannot reach the Dask scheduler at {address}: {why}",
                               field=field) from None
