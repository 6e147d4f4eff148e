"""Shared test helpers (processes, ROS domains, polling). Fixtures wrapping them live in conftest.py."""
