"""Benchmarks and reproduction runs: the only ground-station code that may import
``simulator`` and ``vehicle_agent`` (to fly the real agents in one process)."""
