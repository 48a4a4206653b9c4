"""The viser server the rig runs on, with public share tunnels refused."""

from __future__ import annotations

import logging

import viser

log = logging.getLogger(__name__)


class RigServer(viser.ViserServer):
    """A viser server that never opens a share tunnel to an outside host.

    viser acts on a share request from any connected client; the rig must stay on
    loopback or behind the workshop's authenticating proxy, so such requests are refused.
    """

    def request_share_url(self, verbose: bool = True) -> str | None:
        """Refuse: sharing would expose the rig outside the workshop's own network."""
        log.warning("refused a viser share-URL request: the rig is not shared publicly")
        return None
