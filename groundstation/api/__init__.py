"""The REST API (FastAPI): operators and integrators act through it, never on Zenoh."""
