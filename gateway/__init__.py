"""Zenoh <-> MAVLink gateway (velocity setpoints out, telemetry back onto Zenoh)."""
