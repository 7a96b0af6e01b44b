"""Networked runtime: one OS process per agent over Zenoh, the gateway, the bundled plant, the launcher."""
