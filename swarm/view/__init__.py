"""Seeing the swarm: the decoded channels of a flight (a 3-D scene and per-agent series, in
Foxglove's schemas), written into recordings and served live over Foxglove's WebSocket protocol."""
