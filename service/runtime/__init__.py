"""The transport-neutral runtime: converts wire requests to planner problems and results back, admits requests
within the limits, runs them on the compute pool within their time budget, and holds the settings and telemetry.
Every adapter (HTTP, zenoh, CLI, studies) goes through it."""
