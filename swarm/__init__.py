"""zenoh-swarm: safe and stable formation control for vehicle swarms."""

__version__ = "0.1.0"
