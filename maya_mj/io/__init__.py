"""Streaming out of the simulator and the control port in: the wire format (protocol),
TCP and shared-memory transports, the Python client, and the simulator's side (streams)."""
