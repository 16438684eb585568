"""Ray as an executor: an address where nothing listens is one line at once (the Ray runs
themselves are in test_executors)."""

from __future__ import annotations

from test_errors import bad, written  # noqa: F401 (a helper and a fixture)

SMOKE = ["--profile", "smoke", "--device", "cpu"]


def test_a_ray_address_where_nothing_listens(cli, written):  # noqa: F811
    """Ray itself would retry such an address for minutes; we say so at once, exit 1."""
    import socket

    with socket.socket() as s:  # a loopback port that was free a moment ago
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    args = ["run", "fig5.5", "--method", "base", "--seeds", "2", *SMOKE]
    args += ["--results-dir", written / "R", "--executor", "ray", "--address", f"127.0.0.1:{port}"]
    line = bad(cli, written, *args, code=1)
    assert f"--address 127.0.0.1:{port}: nothing answers there" in line
    assert f"ray start --head --port={port}" in line
