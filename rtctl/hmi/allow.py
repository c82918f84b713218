"""``hmi.allow``: the client addresses the HMI server admits, as ``ipaddress`` networks.

Its own module so that the start-up check of an HMI configuration
(:mod:`rtctl.hmi.sources`, made by ``rtctl run``'s preflight even when no
server is started, as with ``--fast``) does not import the endpoint, which
brings asyncio and pymodbus's server with it.
"""

from __future__ import annotations

import ipaddress


def allowed_networks(allow) -> tuple:
    """The allow-list as ``ipaddress`` networks (``ValueError`` names a bad entry)."""
    return tuple(ipaddress.ip_network(entry, strict=False) for entry in allow)
