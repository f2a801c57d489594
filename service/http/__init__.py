"""The HTTP adapter (FastAPI, uvicorn)."""
