"""The live view: the view channels served over Foxglove's WebSocket protocol (``foxglove-sdk``).

Open ``ws://127.0.0.1:<port>`` in Foxglove (Open connection, Foxglove WebSocket) and load
``deploy/foxglove/swarm_layout.json``. The server listens on loopback unless told otherwise; its
channels are this view's only (a context of their own), advertised as they first carry a message.
"""

from __future__ import annotations

import foxglove

from swarm.view.channels import ChannelSchema

DEFAULT_PORT = 8765


class LiveView:
    """A Foxglove WebSocket server carrying the view channels.

    Parameters
    ----------
    port : int
        TCP port (0: any free one; :attr:`port` says which).
    host : str
        The address it listens on (loopback by default).
    """

    def __init__(self, port: int = DEFAULT_PORT, host: str = "127.0.0.1"):
        self._context = foxglove.Context()
        self._server = foxglove.start_server(name="zenoh-swarm", host=host, port=port, context=self._context)
        self.port: int = self._server.port
        self._channels: dict[str, foxglove.Channel] = {}

    def log(self, topic: str, schema: ChannelSchema, data: bytes, t: float) -> None:
        """One message on ``topic`` at flight time ``t`` (s)."""
        channel = self._channels.get(topic)
        if channel is None:
            channel = self._channels[topic] = foxglove.Channel(
                topic, schema=foxglove.Schema(name=schema.name, encoding=schema.encoding, data=schema.data),
                message_encoding=schema.message_encoding, context=self._context)
        channel.log(data, log_time=int(t * 1e9))

    def close(self) -> None:
        """Stop serving (every client is disconnected)."""
        self._server.stop()
