"""The handover planning service: the planner core, the wire schema, the HTTP and CLI adapters, the studies."""
