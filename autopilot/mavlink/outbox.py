"""Where services put outgoing messages: broadcast to every peer of every link, or reply to one.

Why a separate object: every service sends, but none should know how many links or ground
stations there are. ``reply`` answers only the peer that asked (as the issue requires); a
broadcast goes to all (telemetry, STATUSTEXT, a changed parameter).
"""

from __future__ import annotations

from collections.abc import Sequence

from .links import Link, Peer


class Outbox:
    """Broadcast / reply helper over a set of links."""

    def __init__(self, links: Sequence[Link]) -> None:
        self.links = list(links)

    def broadcast(self, msg) -> None:
        for link in self.links:
            link.send(msg)

    def reply(self, link: Link, peer: Peer, msg) -> None:
        link.send(msg, peer)

    def reply_bulk(self, link: Link, peer: Peer, msg_cls, packer, rows, build) -> int:
        """Many messages of one type to one peer, several to a datagram (`Link.send_bulk`);
        how many went out."""
        return link.send_bulk(peer, msg_cls, packer, rows, build)
