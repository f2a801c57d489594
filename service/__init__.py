"""The handover planning service: its adapters (CLI now; planner core, HTTP and zenoh as they land)."""
