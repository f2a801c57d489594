"""The zenoh adapter: queryables, pub/sub and liveliness over the runtime's planning service."""
